// SPDX-License-Identifier: GPL-3.0-or-later
#include "tools/volume_io/volume_io.hpp"
#include "tools/common/counted.hpp"

#include <cstdio>
#include <itkImage.h>
#include <itkImageFileReader.h>
#include <itkImageIOFactory.h>
#include <itkMetaImageIO.h>
#include <itkNiftiImageIO.h>
#include <itkNrrdImageIO.h>
#include <itkMetaDataObject.h>

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <cstring>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <optional>
#include <regex>
#include <sstream>
#include <vector>

#include <nlohmann/json.hpp>

#include "tools/common/errors.hpp"
#include "tools/common/files.hpp"
#include "tools/common/memory_budget.hpp"
#include "tools/volume_io/itk_readers.hpp"
#include "tools/volume_io/library_chatter.hpp"
#include "tools/common/tool.hpp"
#include "tools/volume_io/dicom_series.hpp"
#include "tools/volume_io/metaimage_header.hpp"
#include "tools/volume_io/nifti_header.hpp"
#include "tools/volume_io/payload_reader.hpp"
#include "tools/volume_io/volume_writer.hpp"

namespace fovea::io {
namespace {

using Image3 = itk::Image<float, 3>;


// Keys the formats write themselves; copying them would fight the writer.
bool is_format_key(const std::string& key) {
    return key.rfind("ITK_", 0) == 0 || key.rfind("NRRD_", 0) == 0;
}

// ITK's NIfTI reader puts every header field into the dictionary (dim[1], srow_x, scl_slope, ...): they describe
// the file as stored, not the volume as read (scaled, in LPS), and would be stale on any output. Only its free
// texts are kept.
bool is_nifti_field(const std::string& key, const std::string& value) {
    const bool text = key == "descrip" || key == "intent_name" || key == "aux_file";
    return !text || value.empty();
}

Metadata string_entries(const itk::MetaDataDictionary& dict, bool nifti) {
    Metadata out;
    for (const auto& key : dict.GetKeys()) {
        // ITK's NRRD reader keeps per-axis slice thicknesses as doubles; resample-iso --method auto reads them
        // (slice_thickness.hpp).
        double thickness = 0.0;
        if (const std::optional<int> axis = slice_thickness_axis(key); axis && itk::ExposeMetaData<double>(dict, key, thickness)) {
            set_slice_thickness(out, *axis, thickness);
            continue;
        }
        if (is_format_key(key)) continue;
        std::string value;
        if (!itk::ExposeMetaData<std::string>(dict, key, value)) continue;
        if (nifti && is_nifti_field(key, value)) continue;
        out[key] = value;
    }
    return out;
}

// Header sniffing for '-': NRRD starts with "NRRD", anything else is tried as MetaImage.
std::string stdin_extension_guess() {
    const int c = std::cin.peek();
    return c == 'N' ? ".nrrd" : ".mha";
}

// Deflate expands at most about 1032:1 (zlib's technical notes), so a gzip stream of b bytes holds at most
// 1032 b bytes: the bound by which a header's claimed size is checked against a compressed file.
constexpr std::uintmax_t deflate_max_ratio = 1032;

// MetaIO reads short data with only a note on stderr and returns garbage, so
// MetaImage data are measured against the header before ITK reads them.
std::string metaimage_data_problem(const std::string& path, const metaimage::Header& header) {
    std::uintmax_t available = 0;
    std::uintmax_t expected = header.compressed ? header.compressed_size.value_or(0) : header.sample_bytes;
    if (header.local()) {
        std::error_code ec;
        const std::uintmax_t size = std::filesystem::file_size(path, ec);
        if (ec || size < header.data_offset) return "no sample data after the header";
        available = size - header.data_offset;
    } else {
        const auto data_path = std::filesystem::path(path).parent_path() / header.data_file;
        std::error_code ec;
        available = std::filesystem::file_size(data_path, ec);
        if (ec) return "data file " + data_path.string() + " is missing or unreadable";
        if (header.header_size > 0) expected += std::uintmax_t(header.header_size);
    }
    if (available < expected)
        return "truncated sample data: " + std::to_string(available) + " of " + std::to_string(expected) + " bytes";
    if (header.compressed && double(available) * double(deflate_max_ratio) < double(header.sample_bytes))
        return "the header declares " + std::to_string(header.sample_bytes) + " bytes of samples, more than the " +
               std::to_string(available) + " compressed bytes can hold";
    return {};
}

struct OpenedIO {
    itk::ImageIOBase::Pointer io;
    VolumeFileInfo info;
    std::optional<PayloadSource> payload = std::nullopt;  // where fovea reads the samples itself; empty: ITK reads them
};

// NRRD header checks made before ITK sees the file. Teem (ITK's NRRD reader)
// leaks on some error paths (found by fuzzing): a per-axis field before
// "dimension", a second "dimension". Such headers are refused here instead.
constexpr std::size_t max_nrrd_field_line = 900;

std::string nrrd_header_problem(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::string line;
    if (!std::getline(in, line) || line.rfind("NRRD000", 0) != 0) return {};
    static const char* per_axis[] = {"sizes", "spacings", "thicknesses", "axis mins", "axismins", "axis maxs", "axismaxs", "centers",
                                     "centerings", "labels", "units", "kinds", "space directions", "space units"};
    bool dimension = false, space = false;
    for (int n = 0; n < 4096 && std::getline(in, line); ++n) {
        if (line.empty() || line == "\r") break;
        if (line[0] == '#' || line.find(":=") != std::string::npos) continue;
        // teem formats a line it cannot parse into a fixed 1025-byte error buffer (biffMsgAddVL): a longer field
        // line overflows it and glibc aborts the process (found by fuzzing). Real field lines are far shorter.
        if (line.size() > max_nrrd_field_line)
            return "NRRD header: a field line of " + std::to_string(line.size()) + " characters (at most " +
                   std::to_string(max_nrrd_field_line) + ")";
        const auto colon = line.find(':');
        if (colon == std::string::npos) continue;
        const std::string field = line.substr(0, colon);
        if (field == "dimension" || field == "space dimension" || field == "space") {
            if (field == "dimension" ? dimension : space) return "NRRD header: a second \"" + field + "\" field";
            (field == "dimension" ? dimension : space) = true;
            continue;
        }
        for (const char* f : per_axis)
            if (field == f && !dimension && !space) return "NRRD header: per-axis field \"" + field + "\" before \"dimension\"";
    }
    return {};
}

// In double: the product of three absurd sizes would wrap around in std::size_t.
double declared_samples(const Geometry& g) { return double(g.size[0]) * double(g.size[1]) * double(g.size[2]); }

// Whether a NRRD's data (attached, or one detached file) can hold the samples its header declares, before
// anything is allocated for them: a header claiming 2.9e16 samples in a 92-byte file (found by fuzzing) is
// refused here, not by a failed allocation. bzip2 and lists of data files are not bounded here (the memory
// check still is).
std::string nrrd_data_problem(const std::string& path, const VolumeFileInfo& info) {
    std::ifstream in(path, std::ios::binary);
    std::string line, encoding = "raw", data_file;
    if (!std::getline(in, line) || line.rfind("NRRD000", 0) != 0) return {};
    while (std::getline(in, line)) {
        if (!line.empty() && line.back() == '\r') line.pop_back();
        if (line.empty()) break;
        const auto colon = line.find(": ");
        if (line[0] == '#' || colon == std::string::npos || line.find(":=") != std::string::npos) continue;
        const std::string field = line.substr(0, colon), value = line.substr(colon + 2);
        if (field == "encoding") {
            encoding = value;  // teem reads its enums in any case ("aScii", found by fuzzing)
            std::transform(encoding.begin(), encoding.end(), encoding.begin(), [](unsigned char c) { return char(std::tolower(c)); });
        }
        if (field == "data file" || field == "datafile") data_file = value;
    }
    std::uintmax_t available = 0;
    std::error_code ec;
    if (data_file.empty()) {
        const std::streamoff header_end = in ? std::streamoff(in.tellg()) : -1;
        const std::uintmax_t size = std::filesystem::file_size(path, ec);
        if (ec || header_end < 0 || size < std::uintmax_t(header_end)) return "no sample data after the header";
        available = size - std::uintmax_t(header_end);
    } else {
        if (data_file.rfind("LIST", 0) == 0 || data_file.find('%') != std::string::npos) return {};
        const auto data_path = std::filesystem::path(path).parent_path() / data_file;
        available = std::filesystem::file_size(data_path, ec);
        if (ec) return {};  // teem names the missing file itself
    }
    const double samples = declared_samples(info.geometry);
    const double bytes = samples * double(pixel_type_bytes(info.pixel_type));
    // The fewest bytes that can hold them in this encoding; any other name (teem refuses bzip2 here) is held to
    // deflate's bound.
    double needed = bytes / double(deflate_max_ratio);
    if (encoding == "raw") needed = bytes;
    else if (encoding == "ascii" || encoding == "txt" || encoding == "text") needed = 2.0 * samples - 1.0;
    else if (encoding == "hex") needed = 2.0 * bytes;
    if (double(available) < needed) {
        std::ostringstream text;
        text.precision(15);
        if (encoding == "raw")
            text << "truncated sample data: " << available << " of " << needed << " bytes";
        else
            text << "the header declares " << samples << " samples, more than the " << available << " bytes of "
                 << encoding << " data can hold";
        return text.str();
    }
    return {};
}

// MetaImage headers go through fovea's strict parser (metaimage_header.hpp says
// why) before MetaIO sees them; the parsed header also sizes the data check.
std::optional<metaimage::Header> checked_metaimage_header(const std::string& shown_name, const std::string& path) {
    const std::string ext = files::extension_of(path);
    if (ext != ".mha" && ext != ".mhd") return std::nullopt;  // ITK's MetaImageIO reads these names only
    std::ifstream in(path, std::ios::binary);
    try {
        return metaimage::parse_header(in);
    } catch (const metaimage::HeaderError& e) {
        throw InputError(shown_name, std::string("unreadable header: ") + e.what());
    }
}

// NIfTI headers go through fovea's reader (nifti_header.hpp says why) before ITK's; the grid is nibabel's choice.
struct CheckedNifti {
    nifti::Header header;
    nifti::GeometryChoice geometry;
};

std::optional<CheckedNifti> checked_nifti(const std::string& shown_name, const std::string& path) {
    if (!nifti::is_nifti_path(path)) return std::nullopt;
    try {
        const nifti::Header header = nifti::read_header(path);
        if (const std::string problem = nifti::data_problem(path, header); !problem.empty()) throw InputError(shown_name, problem);
        return CheckedNifti{header, nifti::choose_geometry(header)};
    } catch (const nifti::HeaderError& e) {
        throw InputError(shown_name, e.what());
    }
}

// Where a NRRD's samples are, when they are one raw or gzip stream fovea reads itself (payload_reader.hpp);
// empty for what teem reads better (ASCII, hex, bzip2, skipped lines or bytes, lists of data files).
std::optional<PayloadSource> nrrd_payload(const std::string& path, PixelType type) {
    std::ifstream in(path, std::ios::binary);
    std::string line, encoding = "raw", endian = "little", data_file;
    if (!std::getline(in, line) || line.rfind("NRRD000", 0) != 0) return std::nullopt;
    while (std::getline(in, line)) {
        if (!line.empty() && line.back() == '\r') line.pop_back();
        if (line.empty()) break;
        const auto colon = line.find(": ");
        if (line[0] == '#' || colon == std::string::npos || line.find(":=") != std::string::npos) continue;
        std::string field = line.substr(0, colon), value = line.substr(colon + 2);
        std::transform(value.begin(), value.end(), value.begin(), [](unsigned char c) { return char(std::tolower(c)); });
        if (field == "encoding") encoding = value;
        else if (field == "endian") endian = value;
        else if (field == "data file" || field == "datafile") data_file = line.substr(colon + 2);
        else if ((field == "byte skip" || field == "byteskip" || field == "line skip" || field == "lineskip") && value != "0")
            return std::nullopt;
    }
    PayloadSource source;
    source.type = type;
    source.big_endian = endian == "big";
    if (encoding == "gzip" || encoding == "gz") source.encoding = PayloadSource::Encoding::gzip;
    else if (encoding != "raw") return std::nullopt;
    if (data_file.empty()) {
        if (!in) return std::nullopt;
        source.file = path;
        source.offset = std::uint64_t(std::streamoff(in.tellg()));
    } else {
        if (data_file.rfind("LIST", 0) == 0 || data_file.find('%') != std::string::npos || data_file.find(' ') != std::string::npos)
            return std::nullopt;
        const std::filesystem::path p(data_file);
        source.file = (p.is_absolute() ? p : std::filesystem::path(path).parent_path() / p).string();
    }
    return source;
}

std::optional<PayloadSource> metaimage_payload(const std::string& path, const metaimage::Header& h, PixelType type) {
    if (h.channels != 1 || h.header_size < 0) return std::nullopt;
    PayloadSource source;
    source.type = type;
    source.big_endian = h.msb;
    source.encoding = h.compressed ? PayloadSource::Encoding::zlib : PayloadSource::Encoding::raw;
    if (h.local()) {
        source.file = path;
        source.offset = h.data_offset;
    } else {
        source.file = (std::filesystem::path(path).parent_path() / h.data_file).string();
        source.offset = std::uint64_t(h.header_size);
    }
    return source;
}

// The file's own sample type: ITK reports a scaled NIfTI as float.
std::optional<PixelType> nifti_sample_type(int datatype) {
    switch (datatype) {
        case 2: return PixelType::uint8;
        case 4: return PixelType::int16;
        case 8: return PixelType::int32;
        case 16: return PixelType::float32;
        case 64: return PixelType::float64;
        case 256: return PixelType::int8;
        case 512: return PixelType::uint16;
        case 768: return PixelType::uint32;
        case 1024: return PixelType::int64;
        case 1280: return PixelType::uint64;
        default: return std::nullopt;
    }
}

std::optional<PayloadSource> nifti_payload(const std::string& path, const nifti::Header& h) {
    const std::optional<PixelType> type = nifti_sample_type(h.datatype);
    if (!type) return std::nullopt;
    PayloadSource source;
    source.file = path;
    source.type = *type;
    source.big_endian = h.swapped;
    // A .nii.gz name on a plain file: ITK's reader (zlib's gzread) reads it as it is, and so does this.
    bool gzip_magic = false;
    if (h.gzipped) {
        unsigned char magic[2] = {0, 0};
        std::ifstream in(path, std::ios::binary);
        in.read(reinterpret_cast<char*>(magic), 2);
        gzip_magic = magic[0] == 0x1f && magic[1] == 0x8b;
    }
    if (gzip_magic) {
        source.encoding = PayloadSource::Encoding::gzip;
        source.skip_inflated = std::uint64_t(h.vox_offset);
    } else {
        source.offset = std::uint64_t(h.vox_offset);
    }
    if (nifti::has_scaling(h)) source.scaling = std::make_pair(h.scl_slope, h.scl_inter);
    return source;
}

// The reader the file's name asks for, and no other: ITK's factory would go on to ask every reader it has,
// and GDCM's aborts the process on some bytes (found by fuzzing: a damaged .nhdr holding "DICM").
itk::ImageIOBase::Pointer io_for_name(const std::string& path) {
    const std::string ext = files::extension_of(path);
    if (ext == ".nrrd" || ext == ".nhdr") return itk::NrrdImageIO::New().GetPointer();
    if (ext == ".mha" || ext == ".mhd") return itk::MetaImageIO::New().GetPointer();
    if (nifti::is_nifti_path(path)) return itk::NiftiImageIO::New().GetPointer();
    return nullptr;
}

// dcm2niix writes a BIDS sidecar beside each NIfTI (scan.nii or scan.nii.gz -> scan.json) holding DICOM's
// SliceThickness, for which NIfTI has no field. dcm2niix stacks the slices along the third axis. Without it
// --method auto would have to estimate the profile, which cannot tell thin slices far apart from thick ones
// (docs/methods.md 4.2).
void read_sidecar_slice_thickness(const std::string& shown_name, VolumeFileInfo& info) {
    if (files::is_stdio(shown_name)) return;
    std::string stem = shown_name;
    for (const char* ext : {".nii.gz", ".nii"})
        if (stem.size() > std::strlen(ext) &&
            std::equal(stem.end() - std::ptrdiff_t(std::strlen(ext)), stem.end(), ext,
                       [](char a, char b) { return std::tolower((unsigned char)a) == b; })) {
            stem.resize(stem.size() - std::strlen(ext));
            break;
        }
    const std::string sidecar = stem + ".json";
    const std::string named = "BIDS sidecar " + std::filesystem::path(sidecar).filename().string();  // beside the file named
    std::error_code ec;
    if (!std::filesystem::is_regular_file(sidecar, ec)) return;
    constexpr std::uintmax_t largest = 1u << 20;  // sidecars are a few kB
    if (std::filesystem::file_size(sidecar, ec) > largest || ec) {
        info.warnings.push_back(named + ": larger than 1 MiB, not read");
        return;
    }
    std::ifstream in(sidecar, std::ios::binary);
    const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
    if (j.is_discarded() || !j.is_object()) {
        info.warnings.push_back(named + ": not a JSON object; its SliceThickness is not used");
        return;
    }
    const auto it = j.find("SliceThickness");
    if (it == j.end()) return;
    if (!it->is_number() || !std::isfinite(it->get<double>()) || it->get<double>() <= 0.0) {
        info.warnings.push_back(named + ": SliceThickness " + it->dump() + " is not a number > 0; not used");
        return;
    }
    set_slice_thickness(info.metadata, 2, it->get<double>());
}

OpenedIO open_volume(const std::string& shown_name, const std::string& path, bool allow_vectors = false) {
    if (const std::string problem = nrrd_header_problem(path); !problem.empty()) throw InputError(shown_name, "unreadable header: " + problem);
    const std::optional<metaimage::Header> metaimage_header = checked_metaimage_header(shown_name, path);
    const std::optional<CheckedNifti> checked = checked_nifti(shown_name, path);
    const std::optional<nifti::GeometryChoice> nifti_geometry =
        checked ? std::optional<nifti::GeometryChoice>(checked->geometry) : std::nullopt;
    LibraryChatter chatter;
    itk::ImageIOBase::Pointer io = io_for_name(path);
    if (!io || !io->CanReadFile(path.c_str()))
        throw InputError(shown_name, "not a NRRD, MetaImage or NIfTI volume (unknown format or unreadable header)");
    try {
        io->SetFileName(path);
        io->ReadImageInformation();
    } catch (const itk::ExceptionObject& e) {
        // MetaIO's own first complaint says more than ITK's "cannot be read".
        const std::string said = chatter.text();
        const std::string reason = said.empty() ? itk_reason(e) : said.substr(0, said.find('\n'));
        throw InputError(shown_name, "unreadable header: " + reason);
    } catch (const std::exception& e) {
        throw InputError(shown_name, std::string("unreadable header: ") + e.what());
    }
    OpenedIO opened{io, {}};
    VolumeFileInfo& info = opened.info;
    const std::string class_name = io->GetNameOfClass();
    info.format = class_name == "NrrdImageIO" ? "NRRD" : class_name == "MetaImageIO" ? "MetaImage"
                  : class_name == "NiftiImageIO" ? "NIfTI" : class_name;
    if (info.format == "NIfTI" && !nifti_geometry)
        throw InputError(shown_name, "NIfTI header was not checked (not a .nii or .nii.gz name)");

    const unsigned components = io->GetNumberOfComponents();
    const bool vector3 = components == 3 && (io->GetPixelType() == itk::IOPixelEnum::VECTOR ||
                                             io->GetPixelType() == itk::IOPixelEnum::COVARIANTVECTOR);
    if (vector3 && !allow_vectors)
        throw InputError(shown_name, "a volume of 3-component vectors (such as gradient-shade's --gradient-out), not scalars: "
                                     "fovea-volume-convert " + shown_name + " -o OUT --component 0|1|2|magnitude takes one "
                                     "component or the vectors' length");
    if (!vector3 && (io->GetPixelType() != itk::IOPixelEnum::SCALAR || components != 1))
        throw InputError(shown_name, "unsupported pixel type " + itk::ImageIOBase::GetPixelTypeAsString(io->GetPixelType()) +
                                         " with " + std::to_string(components) +
                                         " components (fovea reads scalar volumes and 3-component vectors)");
    const auto type = pixel_type_of(io->GetComponentType());
    if (!type)
        throw InputError(shown_name, "unsupported component type " +
                                         itk::ImageIOBase::GetComponentTypeAsString(io->GetComponentType()));
    info.pixel_type = *type;

    const unsigned dims = io->GetNumberOfDimensions();
    if (dims < 1 || dims > 3) throw InputError(shown_name, std::to_string(dims) + "-D images are not supported (1 to 3 axes)");
    info.dimension = int(dims);
    Geometry& g = info.geometry;
    for (unsigned a = 0; a < dims; ++a) {
        g.size[a] = io->GetDimensions(a);
        g.spacing[a] = io->GetSpacing(a);
        g.origin[a] = io->GetOrigin(a);
        const std::vector<double> axis = io->GetDirection(a);
        for (unsigned r = 0; r < 3; ++r) g.direction[r][a] = r < axis.size() ? axis[r] : double(r == a);
    }
    for (unsigned a = 0; a < 3; ++a)
        if (a >= dims)
            for (unsigned r = 0; r < 3; ++r) g.direction[r][a] = double(r == a);
    if (nifti_geometry) {
        // ITK chooses between sform and qform by rules of its own: the grid is nibabel's (nifti_header.hpp).
        if (nifti_geometry->geometry.size != g.size) throw InputError(shown_name, "ITK's NIfTI reader and fovea's disagree on the sizes");
        g = nifti_geometry->geometry;
        info.geometry_source = nifti_geometry->source;
        info.warnings = nifti_geometry->warnings;
    }
    if (const std::string problem = geometry_problem(g); !problem.empty())
        throw InputError(shown_name, "bad geometry: " + problem);
    info.metadata = string_entries(io->GetMetaDataDictionary(), info.format == "NIfTI");
    if (info.format == "NIfTI") read_sidecar_slice_thickness(shown_name, info);
    if (vector3) {
        // The samples are read by ITK's vector reader (vector_volume_io.hpp), after these header checks.
        info.components = 3;
        return opened;
    }
    if (info.format == "NRRD")
        if (const std::string problem = nrrd_data_problem(path, info); !problem.empty()) throw InputError(shown_name, problem);
    if (info.format == "MetaImage") {
        if (!metaimage_header) throw InputError(shown_name, "MetaImage header was not checked (not a .mha or .mhd name)");
        if (const std::string problem = metaimage_data_problem(path, *metaimage_header); !problem.empty())
            throw InputError(shown_name, problem);
        opened.payload = metaimage_payload(path, *metaimage_header, info.pixel_type);
    }
    if (info.format == "NRRD") opened.payload = nrrd_payload(path, info.pixel_type);
    if (info.format == "NIfTI") opened.payload = nifti_payload(path, checked->header);
    return opened;
}

LoadedVolume read_from(const std::string& shown_name, const std::string& path, double max_bytes, int threads) {
    OpenedIO opened = open_volume(shown_name, path);
    const double bytes = declared_samples(opened.info.geometry) * sizeof(float);
    if (bytes > max_bytes)
        throw InputError(shown_name, "the header declares " + mib_text(bytes) + " of samples (as float), more than " +
                                         mib_text(max_bytes) + " (--max-memory; by default this machine's memory)");
    LoadedVolume loaded;
    loaded.info = opened.info;
    if (opened.payload) {
        loaded.volume = Volume(opened.info.geometry, Volume::Uninitialised{});
        try {
            read_payload(*opened.payload, loaded.volume.samples.size(), loaded.volume.samples.data(), threads);
        } catch (const std::runtime_error& e) {
            throw InputError(shown_name, e.what());
        }
        loaded.volume.metadata = opened.info.metadata;
        return loaded;
    }
    auto reader = itk::ImageFileReader<Image3>::New();
    reader->SetImageIO(opened.io);
    reader->SetFileName(path);
    // The reader fills the volume's own buffer (its Allocate() keeps an import pointer that is large
    // enough): no second copy of the samples in fresh pages (R5's 16 MB input: read 23 ms -> 13 ms).
    loaded.volume = Volume(opened.info.geometry, Volume::Uninitialised{});
    reader->GetOutput()->GetPixelContainer()->SetImportPointer(loaded.volume.samples.data(), loaded.volume.samples.size(), false);
    LibraryChatter chatter;
    try {
        reader->Update();
    } catch (const itk::ExceptionObject& e) {
        throw InputError(shown_name, "cannot read the sample data: " + itk_reason(e));
    } catch (const std::exception& e) {
        // MetaIO lets std::length_error and friends through on garbage headers (found by fuzzing).
        throw InputError(shown_name, std::string("cannot read the sample data: ") + e.what());
    }
    if (chatter.text().find("not read completely") != std::string::npos)
        throw InputError(shown_name, "truncated or corrupt sample data");
    Image3* image = reader->GetOutput();
    const auto region = image->GetLargestPossibleRegion();
    Geometry g = opened.info.geometry;
    for (unsigned a = 0; a < 3; ++a)
        if (region.GetSize(a) != g.size[a]) throw InputError(shown_name, "sample data do not match the header's sizes");
    const float* buffer = image->GetBufferPointer();
    if (buffer != loaded.volume.samples.data())  // ITK replaced the container after all
        std::copy(buffer, buffer + g.voxel_count(), loaded.volume.samples.begin());
    loaded.volume.metadata = opened.info.metadata;
    return loaded;
}

}  // namespace

std::string itk_reason(const itk::ExceptionObject& e) {
    std::string text = e.GetDescription();
    if (const auto last = text.rfind("[nrrd] "); last != std::string::npos) {
        text = text.substr(last + 7);
        if (const auto colon = text.find(": "); colon != std::string::npos && text.find(' ') > colon) text = text.substr(colon + 2);
    }
    text = std::regex_replace(text, std::regex(R"((itk::ERROR|ITK ERROR): \w+\(0x[0-9a-fA-F]+\): )"), "");
    std::replace(text.begin(), text.end(), '\n', ' ');
    std::replace(text.begin(), text.end(), '\t', ' ');
    text.erase(std::unique(text.begin(), text.end(), [](char a, char b) { return a == ' ' && b == ' '; }), text.end());
    while (!text.empty() && text.back() == ' ') text.pop_back();
    return text;
}

std::optional<PixelType> pixel_type_of(itk::IOComponentEnum c) {
    using C = itk::IOComponentEnum;
    switch (c) {
        case C::UCHAR: return PixelType::uint8;
        case C::CHAR: return PixelType::int8;
        case C::USHORT: return PixelType::uint16;
        case C::SHORT: return PixelType::int16;
        case C::UINT: return PixelType::uint32;
        case C::INT: return PixelType::int32;
        case C::ULONG: return sizeof(unsigned long) == 8 ? PixelType::uint64 : PixelType::uint32;
        case C::LONG: return sizeof(long) == 8 ? PixelType::int64 : PixelType::int32;
        case C::ULONGLONG: return PixelType::uint64;
        case C::LONGLONG: return PixelType::int64;
        case C::FLOAT: return PixelType::float32;
        case C::DOUBLE: return PixelType::float64;
        default: return std::nullopt;
    }
}

std::size_t pixel_type_bytes(PixelType t) {
    switch (t) {
        case PixelType::uint8: case PixelType::int8: return 1;
        case PixelType::uint16: case PixelType::int16: return 2;
        case PixelType::uint32: case PixelType::int32: case PixelType::float32: return 4;
        case PixelType::uint64: case PixelType::int64: case PixelType::float64: return 8;
    }
    return 8;
}

const char* pixel_type_name(PixelType t) {
    switch (t) {
        case PixelType::uint8: return "uint8";
        case PixelType::int8: return "int8";
        case PixelType::uint16: return "uint16";
        case PixelType::int16: return "int16";
        case PixelType::uint32: return "uint32";
        case PixelType::int32: return "int32";
        case PixelType::uint64: return "uint64";
        case PixelType::int64: return "int64";
        case PixelType::float32: return "float";
        case PixelType::float64: return "double";
    }
    return "?";
}

std::vector<std::string> writable_pixel_type_names() {
    return {"float", "double", "uint8", "int8", "uint16", "int16", "uint32", "int32"};
}

PixelType parse_pixel_type(const std::string& name) {
    static const std::pair<const char*, PixelType> names[] = {
        {"float", PixelType::float32}, {"float32", PixelType::float32}, {"double", PixelType::float64},
        {"float64", PixelType::float64}, {"uint8", PixelType::uint8},   {"uchar", PixelType::uint8},
        {"int8", PixelType::int8},       {"char", PixelType::int8},     {"uint16", PixelType::uint16},
        {"ushort", PixelType::uint16},   {"int16", PixelType::int16},   {"short", PixelType::int16},
        {"uint32", PixelType::uint32},   {"uint", PixelType::uint32},   {"int32", PixelType::int32},
        {"int", PixelType::int32}};
    for (const auto& [n, t] : names)
        if (name == n) return t;
    throw UsageError("--type: unknown pixel type '" + name + "'");
}

const char* const volume_extensions_text = ".nrrd, .nhdr, .mha, .mhd, .nii or .nii.gz";

bool nifti_path(const std::string& path) { return nifti::is_nifti_path(path); }

bool is_volume_path(const std::string& path) {
    if (files::is_stdio(path)) return true;
    const std::string ext = files::extension_of(path);
    return ext == ".nrrd" || ext == ".nhdr" || ext == ".mha" || ext == ".mhd" || nifti::is_nifti_path(path);
}

namespace {

// A folder is a DICOM series (dicom_series.hpp): its header facts, as read_volume_info gives a file's.
VolumeFileInfo dicom_info(const std::string& folder, dicom::Series& series) {
    series = dicom::open_series(folder, dicom_series_choice());
    VolumeFileInfo info;
    info.geometry = series.geometry;
    info.pixel_type = series.pixel_type;
    info.format = "DICOM";
    if (const std::string problem = geometry_problem(info.geometry); !problem.empty())
        throw InputError(folder, "bad geometry: " + problem);
    info.metadata["DICOM_SeriesInstanceUID"] = series.uid;
    if (!series.description.empty()) info.metadata["DICOM_SeriesDescription"] = series.description;
    // The slice profile for resample-iso --method auto, under the key the NRRD reader uses (slice_thickness.hpp).
    if (series.slice_thickness > 0) set_slice_thickness(info.metadata, 2, series.slice_thickness);
    info.geometry_source = "DICOM " + counted(series.files.size(), "slice") + " sorted along the normal";
    info.warnings = series.warnings;
    return info;
}

bool is_folder(const std::string& path) {
    std::error_code ec;
    return !files::is_stdio(path) && std::filesystem::is_directory(path, ec);
}

}  // namespace

std::vector<std::string> dicom_series_lines(const std::string& folder) {
    std::vector<std::string> out;
    for (const dicom::SeriesSummary& s : dicom::list_series(folder))
        out.push_back(s.uid + "  " + counted(s.files, "file") + (s.description.empty() ? "" : "  " + s.description));
    return out;
}

VolumeFileInfo read_volume_info(const std::string& path, bool allow_vectors) {
    if (is_folder(path)) {
        dicom::Series series;
        return dicom_info(path, series);
    }
    files::check_input_file(path);
    if (files::is_stdio(path)) {
        files::SpooledStdin spooled(stdin_extension_guess());
        return open_volume(path, spooled.path().string(), allow_vectors).info;
    }
    return open_volume(path, path, allow_vectors).info;
}

LoadedVolume read_volume(const std::string& path, double max_bytes, int threads) {
    if (!(max_bytes > 0.0)) max_bytes = physical_memory_bytes();
    if (is_folder(path)) {
        dicom::Series series;
        LoadedVolume loaded;
        loaded.info = dicom_info(path, series);
        const double bytes = declared_samples(loaded.info.geometry) * sizeof(float);
        if (bytes > max_bytes)
            throw InputError(path, "the series holds " + mib_text(bytes) + " of samples (as float), more than " +
                                       mib_text(max_bytes) + " (--max-memory; by default this machine's memory)");
        loaded.volume = Volume(loaded.info.geometry, Volume::Uninitialised{});
        dicom::read_series(path, series, loaded.volume.samples.data());
        loaded.volume.metadata = loaded.info.metadata;
        return loaded;
    }
    files::check_input_file(path);
    if (files::is_stdio(path)) {
        files::SpooledStdin spooled(stdin_extension_guess());
        return read_from(path, spooled.path().string(), max_bytes, threads);
    }
    return read_from(path, path, max_bytes, threads);
}

Metadata output_metadata(const Metadata& own, const Metadata& extra) {
    Metadata out;
    for (const Metadata* m : {&own, &extra})
        for (const auto& [key, value] : *m)
            if (!is_format_key(key) || is_slice_thickness_key(key)) out[key] = value;
    return out;
}

WriteResult write_volume(const Volume& volume, const std::string& path, const WriteOptions& options, const Metadata& extra) {
    if (!is_volume_path(path))
        throw UsageError(path + ": unsupported volume format '" + files::extension_of(path) + "' (use " + volume_extensions_text + ")");
    if (volume.samples.size() != volume.geometry.voxel_count())
        throw std::logic_error("write_volume: sample count does not match the geometry");
    const Metadata metadata = output_metadata(volume.metadata, extra);
    files::PendingOutput pending(path, ".nrrd");
    WriteResult result;
    result.clamped = write_volume_file(volume, metadata, pending.write_path(), path, options);
    pending.commit();
    return result;
}

}  // namespace fovea::io
