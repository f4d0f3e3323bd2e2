// SPDX-License-Identifier: GPL-3.0-or-later
// Round trips through every volume format, geometry and metadata included,
// on synthetic volumes and on every real volume in tests/data.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <unistd.h>

#include "test_data.hpp"
#include "tools/common/errors.hpp"
#include "tools/volume_io/volume_io.hpp"

namespace fs = std::filesystem;
using namespace fovea;

namespace {

fs::path scratch() {
    static const fs::path dir = [] {
        const fs::path d = fs::temp_directory_path() / ("fovea-test-io-" + std::to_string(::getpid()));
        fs::remove_all(d);
        fs::create_directories(d);
        return d;
    }();
    return dir;
}

std::string read_text(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// Oblique (rotated about two axes), anisotropic, off-centre, odd sizes.
Volume synthetic_volume() {
    Geometry g;
    g.size = {7, 5, 3};
    g.spacing = {0.7, 1.3, 3.1};
    g.origin = {-12.5, 40.25, 7.125};
    const double a = 0.4, b = -0.25;
    const Mat3 rx{{{1, 0, 0}, {0, std::cos(a), -std::sin(a)}, {0, std::sin(a), std::cos(a)}}};
    const Mat3 rz{{{std::cos(b), -std::sin(b), 0}, {std::sin(b), std::cos(b), 0}, {0, 0, 1}}};
    g.direction = multiply(rz, rx);
    Volume v(g);
    for (std::size_t i = 0; i < v.samples.size(); ++i) v.samples[i] = float(std::sin(0.37 * double(i)) * 1000.0 - 20.0);
    v.metadata["fovea_note"] = "round trip";
    v.metadata["modality"] = "CT";
    return v;
}

// ITK stores "space directions" = spacing x direction in 17 significant
// digits and recovers spacing as a norm: exact to a few ulps, not bit-exact.
void check_same_geometry(const Geometry& a, const Geometry& b) {
    CHECK(a.size == b.size);
    for (int r = 0; r < 3; ++r) {
        CHECK(a.spacing[r] == Approx(b.spacing[r]).epsilon(1e-12));
        CHECK(a.origin[r] == Approx(b.origin[r]).epsilon(1e-12).margin(1e-12));
        for (int c = 0; c < 3; ++c) CHECK(a.direction[r][c] == Approx(b.direction[r][c]).margin(1e-12));
    }
}

}  // namespace

TEST_CASE("float volumes round-trip exactly through every format", "[io]") {
    const Volume original = synthetic_volume();
    const std::string name = GENERATE(as<std::string>{}, "v.nrrd", "vz.nrrd", "v.nhdr", "vz.nhdr", "v.mha", "vz.mha", "v.mhd");
    const bool compress = name[1] == 'z';
    const std::string path = (scratch() / name).string();
    io::write_volume(original, path, {io::PixelType::float32, compress});
    const io::LoadedVolume back = io::read_volume(path);
    INFO(name);
    check_same_geometry(back.volume.geometry, original.geometry);
    CHECK(back.info.pixel_type == io::PixelType::float32);
    CHECK(back.volume.samples == original.samples);
    CHECK(back.volume.metadata.at("fovea_note") == "round trip");
    CHECK(back.volume.metadata.at("modality") == "CT");
}

TEST_CASE("a plain NIfTI file named .nii.gz reads as it is, as ITK's reader reads it", "[io]") {
    const Volume original = synthetic_volume();
    const fs::path plain = scratch() / "plain.nii", misnamed = scratch() / "plain-misnamed.nii.gz";
    io::write_volume(original, plain.string());
    fs::copy_file(plain, misnamed, fs::copy_options::overwrite_existing);
    const io::LoadedVolume back = io::read_volume(misnamed.string());
    CHECK(back.volume.samples == original.samples);
}

TEST_CASE("integer outputs round and clamp, and count what they clamp", "[io]") {
    Volume v = synthetic_volume();
    v.samples[0] = 1e6f;
    v.samples[1] = -1e6f;
    v.samples[2] = std::numeric_limits<float>::quiet_NaN();
    v.samples[3] = 2.5f;   // ties round to even
    v.samples[4] = -3.49f;
    const std::string path = (scratch() / "i16.nrrd").string();
    const io::WriteResult result = io::write_volume(v, path, {io::PixelType::int16, false});
    CHECK(result.clamped == 3);
    const io::LoadedVolume back = io::read_volume(path);
    CHECK(back.info.pixel_type == io::PixelType::int16);
    CHECK(back.volume.samples[0] == 32767.0f);
    CHECK(back.volume.samples[1] == -32768.0f);
    CHECK(back.volume.samples[2] == 0.0f);
    CHECK(back.volume.samples[3] == 2.0f);
    CHECK(back.volume.samples[4] == -3.0f);
    for (std::size_t i = 5; i < v.samples.size(); ++i) REQUIRE(back.volume.samples[i] == std::nearbyint(v.samples[i]));

    const io::WriteResult as_uint8 = io::write_volume(v, (scratch() / "u8.mha").string(), {io::PixelType::uint8, false});
    std::size_t outside = 0;
    for (float s : v.samples) outside += !(std::nearbyint(s) >= 0.0f && std::nearbyint(s) <= 255.0f);
    CHECK(as_uint8.clamped == outside);
}

TEST_CASE("every real volume round-trips through NRRD, NHDR and MetaImage in its own pixel type", "[io][realdata]") {
    for (const char* name : real_volumes) {
        const std::string path = test_data(name);
        INFO(name);
        const io::LoadedVolume original = io::read_volume(path);
        const io::VolumeFileInfo header = io::read_volume_info(path);
        CHECK(header.geometry == original.volume.geometry);
        CHECK(header.pixel_type == original.info.pixel_type);
        for (const char* ext : {".nrrd", ".nhdr", ".mha", ".mhd"}) {
            const std::string out = (scratch() / (std::string("real") + ext)).string();
            io::write_volume(original.volume, out, {original.info.pixel_type, std::string(ext) == ".nrrd"});
            const io::LoadedVolume back = io::read_volume(out);
            INFO(ext);
            CHECK(back.info.pixel_type == original.info.pixel_type);
            check_same_geometry(back.volume.geometry, original.volume.geometry);
            CHECK(back.volume.samples == original.volume.samples);
        }
    }
}

TEST_CASE("real volumes carry the geometry their provenance states", "[io][realdata]") {
    // Values from tests/data/PROVENANCE.md.
    {
        const std::string path = test_data("ct_chest_ctchest4.mha");
        const auto info = io::read_volume_info(path);
        CHECK(info.pixel_type == io::PixelType::int32);
        CHECK(info.geometry.size == Index3{128, 128, 34});
        CHECK(info.geometry.direction[0][0] == Approx(-1.0).epsilon(1e-12));
        CHECK(info.geometry.direction[1][1] == Approx(-1.0).epsilon(1e-12));
        CHECK(info.geometry.origin[2] == Approx(-340.25));
    }
    {
        const std::string path = test_data("mr_brain_pd_oblique_series.nrrd");
        const auto info = io::read_volume_info(path);
        CHECK(info.pixel_type == io::PixelType::int16);
        CHECK(info.geometry.spacing[2] == Approx(7.000524).epsilon(1e-6));
        // 7.7 degrees about x.
        CHECK(std::acos(info.geometry.direction[1][1]) * 180.0 / M_PI == Approx(7.7).margin(0.05));
    }
}

TEST_CASE("unsupported and broken files fail with InputError naming the file", "[io]") {
    const fs::path dir = scratch();
    auto write = [&](const std::string& name, const std::string& text) {
        std::ofstream(dir / name, std::ios::binary) << text;
        return (dir / name).string();
    };
    const std::string nrrd_head = "NRRD0004\ntype: float\ndimension: 3\nencoding: raw\nendian: little\n";
    struct Case {
        std::string path, message;
    };
    const Case cases[] = {
        {(dir / "absent.nrrd").string(), "no such file"},
        {dir.string(), "a folder with no DICOM images"},
        {write("garbage.nrrd", "this is not a volume\n"), "not a NRRD, MetaImage or NIfTI volume"},
        {write("short.nrrd", nrrd_head + "sizes: 4 4 4\n\n0123456789"), "truncated sample data: 10 of 256 bytes"},
        // ./dev fuzz's finding: 2.9e16 samples declared in a 92-byte file reached the allocation.
        {write("huge-ascii.nrrd", "NRRD0004\ntype: float\ndimension: 2\nsizes: 28888888888888888 2\nencoding: ascii\n\n1 2 3  12\n"),
         "samples, more than the 10 bytes of ascii data can hold"},
        {write("huge-gzip.nrrd", nrrd_head.substr(0, nrrd_head.find("encoding")) + "sizes: 1000 1000 1000\nencoding: gzip\nendian: little\n\nxxxx"),
         "more than the 4 bytes of gzip data can hold"},
        // teem formats an unparseable field line into a 1025-byte buffer; a longer one aborted the process (fuzzing).
        {write("long-line.nhdr", "NRRD0004\ntyp" + std::string(1300, 'x') + "\nsizes: 2 2 2\nencoding: raw\n\n"),
         "a field line of 1303 characters"},
        // Three sizes whose product wraps around in 64 bits (teem refuses it itself).
        {write("wrap.nrrd", nrrd_head + "sizes: 4294967296 4294967296 2\n\n0123"), "too large"},
        {write("huge-gzip.mha", "ObjectType = Image\nNDims = 3\nDimSize = 1000 1000 1000\nElementType = MET_FLOAT\n"
                                "CompressedData = True\nElementDataFile = LOCAL\nxxxx"),
         "more than the 4 compressed bytes can hold"},
        {write("short.mha", "ObjectType = Image\nNDims = 3\nDimSize = 4 4 4\nElementType = MET_FLOAT\nElementDataFile = LOCAL\n0123"),
         "truncated sample data: 4 of 256 bytes"},
        {write("zero.nrrd", nrrd_head + "sizes: 4 0 4\n\n"), "size is zero"},
        {write("zero.mha", "ObjectType = Image\nNDims = 3\nDimSize = 4 0 4\nElementType = MET_FLOAT\nElementDataFile = LOCAL\n"),
         "axis 1 has size 0"},
        {write("complex.nrrd", "NRRD0004\ntype: float\ndimension: 4\nsizes: 2 4 4 4\nkinds: complex domain domain domain\n"
                               "encoding: raw\nendian: little\n\n"),
         "unsupported pixel type complex"},
        {write("vector.mha", "ObjectType = Image\nNDims = 3\nDimSize = 4 4 4\nElementNumberOfChannels = 3\n"
                             "ElementType = MET_FLOAT\nElementDataFile = LOCAL\n"),
         "a volume of 3-component vectors"},
        {write("rgba.mha", "ObjectType = Image\nNDims = 3\nDimSize = 4 4 4\nElementNumberOfChannels = 4\n"
                           "ElementType = MET_FLOAT\nElementDataFile = LOCAL\n"),
         "unsupported pixel type vector with 4 components"},
        {write("nodata.mhd", "ObjectType = Image\nNDims = 3\nDimSize = 4 4 4\nElementType = MET_FLOAT\nElementDataFile = gone.raw\n"),
         "is missing"},
    };
    for (const auto& c : cases) {
        INFO(c.path);
        CHECK_THROWS_AS(io::read_volume(c.path), InputError);
        CHECK_THROWS_WITH(io::read_volume(c.path), Catch::StartsWith(c.path + ": ") && Catch::Contains(c.message));
    }
}

// fovea's strict MetaImage header parser (tools/volume_io/metaimage_header.hpp) stands between
// files and ITK's MetaIO, which sizes its copies by whatever NDims it parsed. The first case is
// the heap overwrite the fuzzer found: MetaIO takes ':' for '=', so "NDims: 60" escaped the old
// '='-only check and CenterOfRotation then wrote 60 doubles into a 10-element member.
TEST_CASE("MetaImage headers that MetaIO would misread are refused before it reads them", "[io][fuzz-regression]") {
    const fs::path dir = scratch();
    auto write = [&](const std::string& name, const std::string& text) {
        std::ofstream(dir / name, std::ios::binary) << text;
        return (dir / name).string();
    };
    std::string sixty_numbers;
    for (int i = 0; i < 60; ++i) {  // appended: "x" + std::string(...) trips GCC 12's false -Wrestrict at -O3
        sixty_numbers += i % 20 ? ' ' : '\n';
        sixty_numbers += "1234.5";
    }
    const std::string head = "ObjectType = Image\nNDims = 3\n", tail = "DimSize = 2 2 1\nElementType = MET_UCHAR\nElementDataFile = LOCAL\nabcd";
    struct Case {
        std::string path, message;
    };
    const Case cases[] = {
        {write("colon-ndims.mha", "ObjectType = Image\nNDims: 60\nCenterOfRotation =" + sixty_numbers + "\n" + tail),
         "unreadable header: MetaImage header line 2 is not \"Key = value\""},
        // A line without '=' shifted MetaIO's view: it took the next line's value and read the data as header.
        {write("no-separator.mha", head + "Comment\nElementDataFile = LOCAL\nName = " + std::string(450, 'x') + "\n" + tail),
         "MetaImage header line 3 is not \"Key = value\""},
        {write("colon-key.mha", "ObjectType = Image\nNDims: = 60\n" + tail), "line 2 has ':' in its key \"NDims:\""},
        {write("indented-ndims.mha", "ObjectType = Image\n  NDims = 60\n" + tail), "MetaImage NDims must be 1, 2 or 3"},
        {write("short-center.mha", head + "CenterOfRotation = 0 0\n" + tail), "CenterOfRotation must be 3 finite numbers (NDims = 3)"},
        {write("long-center.mha", head + "CenterOfRotation = 0 0 0 0\n" + tail), "CenterOfRotation must be 3 finite numbers"},
        {write("nan-matrix.mha", head + "TransformMatrix = 1 0 0 0 nan 0 0 0 1\n" + tail), "TransformMatrix must be 9 finite numbers"},
        {write("huge-spacing.mha", head + "ElementSpacing = 1 1e999 1\n" + tail), "ElementSpacing must be 3 finite numbers"},
        {write("spacing-first.mha", "ElementSpacing = 1 1 1\n" + head + tail), "ElementSpacing comes before NDims"},
        {write("two-ndims.mha", head + "NDims = 3\n" + tail), "a second \"NDims\" line"},
        {write("empty-value.mha", head + "fovea_note =\n" + tail), "fovea_note has no value"},
        {write("separator-value.mha", head + "Comment = : x\n" + tail), "Comment value starts with ':'"},
        {write("array-type.mha", head + "DimSize = 2 2 1\nElementType = MET_UCHAR_ARRAY\nElementDataFile = LOCAL\n"),
         "ElementType \"MET_UCHAR_ARRAY\" is not a scalar type"},
        {write("ascii.mha", head + "BinaryData = False\n" + tail), "ASCII sample data (BinaryData = False) are not supported"},
        {write("maybe.mha", head + "CompressedData = Maybe\n" + tail), "CompressedData must be True or False"},
        {write("mesh.mha", "ObjectType = Mesh\nNDims = 3\n" + tail), "ObjectType is \"Mesh\", not \"Image\""},
        {write("orientation.mha", head + "AnatomicalOrientation = RAIX\n" + tail), "AnatomicalOrientation must be 3 letters"},
        {write("control.mha", head + "Name = a\x01z\n" + tail), "line 3 holds a control character"},
        {write("bare-cr.mha", head + "Name = a\rDimSize = 9 9 9\n" + tail), "line 3 holds a control character"},
        {write("fraction.mha", head + "DimSize = 2 2.5 1\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n"),
         "DimSize must be whole numbers below 2^31"},
        {write("overflow.mha", head + "DimSize = 2147483647 2147483647 2147483647\nElementType = MET_DOUBLE\nElementDataFile = LOCAL\n"),
         "DimSize overflows the sample data size"},
        {write("channels.mha", head + "ElementNumberOfChannels = 0\n" + tail), "ElementNumberOfChannels must be an integer from 1 to 4096"},
        {write("local-offset.mha", head + "HeaderSize = 4\n" + tail), "HeaderSize is only supported with a separate ElementDataFile"},
        {write("no-type.mha", head + "DimSize = 2 2 1\nElementDataFile = LOCAL\n"), "MetaImage header has no ElementType line"},
        {write("no-data-line.mha", head + "DimSize = 2 2 1\nElementType = MET_UCHAR\n"), "MetaImage header has no ElementDataFile line"},
    };
    for (const auto& c : cases) {
        INFO(c.path);
        CHECK_THROWS_AS(io::read_volume_info(c.path), InputError);
        CHECK_THROWS_WITH(io::read_volume_info(c.path), Catch::StartsWith(c.path + ": unreadable header: MetaImage ") &&
                                                          Catch::Contains(c.message));
    }
}

// The parser must not refuse what MetaIO reads well: every known field in a valid form,
// CRLF line ends, blank lines, metadata keys (with spaces), and ':' inside a value.
TEST_CASE("a MetaImage header with every field MetaIO knows, CRLF and metadata reads back", "[io]") {
    const fs::path path = scratch() / "every-field.mha";
    {
        std::ofstream out(path, std::ios::binary);
        out << "ObjectType = Image\r\nObjectSubType = Scan\r\nComment = made at 12:30 = noon\r\nAcquisitionDate = 2026.12.14\r\n"
               "NDims = 3\r\nName = every field\r\nID = 4\r\nParentID = -1\r\nColor = 1 0.5 0 1\r\n\r\n"
               "BinaryData = True\r\nBinaryDataByteOrderMSB = False\r\nElementByteOrderMSB = False\r\nCompressedData = False\r\n"
               "TransformMatrix = 0 1 0 -1 0 0 0 0 1\r\nOffset = 1.5 -2 +3e1\r\nCenterOfRotation = 0 0 0\r\n"
               "AnatomicalOrientation = RAI\r\nDistanceUnits = mm\r\nElementSpacing = 0.5 .25 2.\r\nElementSize = 0.5 0.25 2\r\n"
               "Modality = MET_MOD_CT\r\nSequenceID = 0 0 0\r\nElementMin = 0\r\nElementMax = 255\r\nElementNBits = 8\r\n"
               "ElementToIntensityFunctionSlope = 1\r\nElementToIntensityFunctionOffset = 0\r\nElementNumberOfChannels = 1\r\n"
               "space origin = (1,2,3)\r\nfovea_note = kept\r\nDimSize = 2 2 1\r\nHeaderSize = 0\r\nElementType = MET_UCHAR\r\n"
               "ElementDataFile = LOCAL\r\n";
        out.write("\x01\x02\x03\x04", 4);
    }
    const auto loaded = io::read_volume(path.string());
    const Geometry& g = loaded.volume.geometry;
    CHECK(g.size == Index3{2, 2, 1});
    // Exact: short decimal fractions of powers of two.
    CHECK(g.spacing[0] == 0.5);
    CHECK(g.spacing[1] == 0.25);
    CHECK(g.spacing[2] == 2.0);
    CHECK(g.origin[0] == 1.5);
    CHECK(g.origin[2] == 30.0);
    CHECK(std::vector<float>(loaded.volume.samples.begin(), loaded.volume.samples.end()) == std::vector<float>{1, 2, 3, 4});
    CHECK(loaded.volume.metadata.at("fovea_note") == "kept");
}

TEST_CASE("NRRD slice thicknesses reach the metadata, the NRRD writer keeps them and MetaImage has no field", "[io]") {
    const fs::path in = scratch() / "thick.nrrd";
    {
        std::ofstream f(in, std::ios::binary);
        f << "NRRD0004\ntype: float\ndimension: 3\nspace: left-posterior-superior\nsizes: 2 2 2\n"
             "space directions: (1,0,0) (0,1,0) (0,0,3)\nthicknesses: nan nan 3.5\nkinds: domain domain domain\n"
             "endian: little\nencoding: raw\nspace origin: (0,0,0)\n\n";
        const float zeros[8] = {};
        f.write(reinterpret_cast<const char*>(zeros), sizeof zeros);
    }
    const Volume v = io::read_volume(in.string()).volume;
    REQUIRE(v.metadata.count("NRRD_thicknesses[2]") == 1);
    CHECK(std::stod(v.metadata.at("NRRD_thicknesses[2]")) == 3.5);
    CHECK(v.metadata.count("NRRD_thicknesses[0]") == 0);  // nan: no thickness
    const fs::path out = scratch() / "thick-copy.nrrd";
    io::write_volume(v, out.string());
    const Volume copy = io::read_volume(out.string()).volume;
    CHECK(io::slice_thickness(copy.metadata, 2) == 3.5);
    CHECK(!io::slice_thickness(copy.metadata, 0));
    CHECK(read_text(out).find("\nthicknesses: nan nan 3.5\n") != std::string::npos);
    const fs::path mha = scratch() / "thick-copy.mha";
    io::write_volume(v, mha.string());
    CHECK(read_text(mha).find("thickness") == std::string::npos);
    CHECK(io::read_volume(mha.string()).volume.metadata.count("NRRD_thicknesses[2]") == 0);
    Volume resampled = v;
    io::drop_slice_thickness(resampled.metadata);
    const fs::path dropped = scratch() / "thick-dropped.nrrd";
    io::write_volume(resampled, dropped.string());
    CHECK(read_text(dropped).find("thicknesses") == std::string::npos);
}
