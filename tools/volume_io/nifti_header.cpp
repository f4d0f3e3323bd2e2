// SPDX-License-Identifier: GPL-3.0-or-later
#include "tools/volume_io/nifti_header.hpp"

#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <sstream>

namespace fovea::io::nifti {
namespace {

constexpr std::size_t header_bytes = 348;
// Deflate expands at most about 1032:1 (zlib's technical notes).
constexpr double deflate_max_ratio = 1032.0;

std::string lower(std::string s) {
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    return s;
}

bool ends_with(const std::string& s, const std::string& tail) {
    return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

// Fields at their NIfTI-1 byte offsets, swapped when the header is the other endianness.
class Fields {
public:
    Fields(const unsigned char* bytes, bool swapped) : bytes_(bytes), swapped_(swapped) {}
    template <class T>
    T at(std::size_t offset) const {
        unsigned char b[sizeof(T)];
        std::memcpy(b, bytes_ + offset, sizeof(T));
        if (swapped_) std::reverse(b, b + sizeof(T));
        T v;
        std::memcpy(&v, b, sizeof(T));
        return v;
    }

private:
    const unsigned char* bytes_;
    bool swapped_;
};

std::string text(double v) {
    std::ostringstream out;
    out.precision(6);
    out << v;
    return out.str();
}

// The bytes per voxel of the scalar types fovea reads (NIfTI DT_* codes), 0 for the others.
int datatype_bits(int datatype) {
    switch (datatype) {
        case 2: case 256: return 8;           // uint8, int8
        case 4: case 512: return 16;          // int16, uint16
        case 8: case 768: case 16: return 32;  // int32, uint32, float32
        case 64: case 1024: case 1280: return 64;  // float64, int64, uint64
        default: return 0;
    }
}

// The quaternion's rotation with qfac and pixdim (Nifti1Header.get_qform), in double. Near a half turn
// a = sqrt(1 - b^2 - c^2 - d^2) is lost in the float32 rounding of b, c, d (a spurious a = 2e-4 tilts a 220 mm
// grid by 0.1 mm): below 1e-7 it is 0 and (b, c, d) renormalised, as niftilib's nifti_quatern_to_mat44 does.
Affine qform_affine(double b, double c, double d, double qfac, const std::array<double, 3>& zooms,
                    const std::array<double, 3>& offset) {
    double a = 1.0 - (b * b + c * c + d * d);
    if (a < 1e-7) {
        const double norm = std::sqrt(b * b + c * c + d * d);
        if (norm > 0.0) b /= norm, c /= norm, d /= norm;
        a = 0.0;
    } else {
        a = std::sqrt(a);
    }
    const double r[3][3] = {{a * a + b * b - c * c - d * d, 2 * b * c - 2 * a * d, 2 * b * d + 2 * a * c},
                            {2 * b * c + 2 * a * d, a * a + c * c - b * b - d * d, 2 * c * d - 2 * a * b},
                            {2 * b * d - 2 * a * c, 2 * c * d + 2 * a * b, a * a + d * d - c * c - b * b}};
    const double scale[3] = {zooms[0], zooms[1], zooms[2] * (qfac < 0 ? -1.0 : 1.0)};
    Affine m{};
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) m[i][j] = r[i][j] * scale[j];
        m[i][3] = offset[i];
    }
    return m;
}

// RAS affine -> LPS geometry; empty problem text when it is a rotation times positive spacings.
std::string to_geometry(const Affine& ras, const std::array<std::size_t, 3>& size, Geometry& g) {
    g.size = {size[0], size[1], size[2]};
    for (int j = 0; j < 3; ++j) {
        double norm = 0.0;
        for (int i = 0; i < 3; ++i) norm += ras[i][j] * ras[i][j];
        norm = std::sqrt(norm);
        if (!(norm > 0.0) || !std::isfinite(norm)) return "axis " + std::to_string(j) + " has zero or non-finite length";
        g.spacing[j] = norm;
        for (int i = 0; i < 3; ++i) g.direction[i][j] = (i < 2 ? -ras[i][j] : ras[i][j]) / norm;
    }
    for (int i = 0; i < 3; ++i) g.origin[i] = i < 2 ? -ras[i][3] : ras[i][3];
    double shear = 0.0;
    for (int a = 0; a < 3; ++a)
        for (int b = a + 1; b < 3; ++b) {
            double dot = 0.0;
            for (int i = 0; i < 3; ++i) dot += g.direction[i][a] * g.direction[i][b];
            shear = std::max(shear, std::abs(dot));
        }
    // float32 matrix entries: about 1e-7 of rounding; a real shear is far above 1e-4.
    if (shear > 1e-4) return "its axes are not perpendicular (largest cosine " + text(shear) + ")";
    return {};
}

// The largest distance between where the two affines put the corners of the grid, in mm.
double corner_distance(const Affine& a, const Affine& b, const std::array<std::size_t, 3>& size) {
    double worst = 0.0;
    for (int corner = 0; corner < 8; ++corner) {
        const double index[3] = {corner & 1 ? double(size[0] - 1) : 0.0, corner & 2 ? double(size[1] - 1) : 0.0,
                                 corner & 4 ? double(size[2] - 1) : 0.0};
        double d2 = 0.0;
        for (int i = 0; i < 3; ++i) {
            double pa = a[i][3], pb = b[i][3];
            for (int j = 0; j < 3; ++j) pa += a[i][j] * index[j], pb += b[i][j] * index[j];
            d2 += (pa - pb) * (pa - pb);
        }
        worst = std::max(worst, std::sqrt(d2));
    }
    return worst;
}

// How many bytes a gzip file decompresses to, at least `wanted` of them if it has them. ITK's NIfTI reader
// reads a truncated .nii.gz without complaint (the rest of the volume is left as it was), so it is measured
// first. The trailer of a one-member gzip file (the usual: gzip, pigz, nibabel) states its size mod 2^32,
// which settles it without decompressing; anything else (bgzip's many members, a truncated file whose last
// 4 bytes are data) is counted through zlib.
double gzip_content_bytes(const std::string& path, std::uint64_t wanted) {
    {
        std::FILE* f = std::fopen(path.c_str(), "rb");
        unsigned char trailer[4] = {0, 0, 0, 0};
        bool read = f && std::fseek(f, -4, SEEK_END) == 0 && std::fread(trailer, 1, 4, f) == 4;
        if (f) std::fclose(f);
        const std::uint32_t isize = std::uint32_t(trailer[0]) | std::uint32_t(trailer[1]) << 8 |
                                    std::uint32_t(trailer[2]) << 16 | std::uint32_t(trailer[3]) << 24;
        // A cut stream passes only if its last 4 bytes happen to equal the size (odds 2^-32); from 4 GiB on
        // the size mod 2^32 says too little, and the count runs.
        if (read && isize == std::uint32_t(wanted) && wanted < (std::uint64_t(1) << 32)) return double(wanted);
    }
    gzFile in = gzopen(path.c_str(), "rb");
    if (!in) return 0.0;
    std::vector<unsigned char> buffer(1 << 20);
    std::uint64_t total = 0;
    for (;;) {
        const int n = gzread(in, buffer.data(), unsigned(buffer.size()));
        if (n <= 0) break;
        total += std::uint64_t(n);
        if (total >= wanted) break;
    }
    gzclose(in);
    return double(total);
}

}  // namespace

bool is_nifti_path(const std::string& path) {
    const std::string p = lower(path);
    return ends_with(p, ".nii") || ends_with(p, ".nii.gz");
}

Header read_header(const std::string& path) {
    Header h;
    h.gzipped = ends_with(lower(path), ".gz");
    unsigned char bytes[header_bytes];
    int got = 0;
    {
        gzFile in = gzopen(path.c_str(), "rb");  // reads plain files as they are too
        if (!in) throw HeaderError("cannot open the file");
        got = gzread(in, bytes, unsigned(header_bytes));
        gzclose(in);
    }
    if (got != int(header_bytes))
        throw HeaderError("truncated NIfTI header: " + std::to_string(std::max(got, 0)) + " of 348 bytes");
    std::int32_t sizeof_hdr = 0;
    std::memcpy(&sizeof_hdr, bytes, 4);
    if (sizeof_hdr == 540 || __builtin_bswap32(std::uint32_t(sizeof_hdr)) == 540u)
        throw HeaderError("a NIfTI-2 header (fovea reads NIfTI-1; nibabel can convert it)");
    if (sizeof_hdr != 348) {
        if (__builtin_bswap32(std::uint32_t(sizeof_hdr)) != 348u) throw HeaderError("not a NIfTI-1 file (sizeof_hdr is not 348)");
        h.swapped = true;
    }
    const Fields f(bytes, h.swapped);
    if (std::memcmp(bytes + 344, "n+1\0", 4) != 0) {
        if (std::memcmp(bytes + 344, "ni1\0", 4) == 0)
            throw HeaderError("a NIfTI header of a .hdr/.img pair (fovea reads single-file .nii and .nii.gz)");
        throw HeaderError("not a NIfTI-1 file (magic is not \"n+1\")");
    }
    for (int i = 0; i < 8; ++i) h.dim[i] = f.at<std::int16_t>(40 + 2 * i);
    h.intent_code = f.at<std::int16_t>(68);
    h.datatype = f.at<std::int16_t>(70);
    h.bitpix = f.at<std::int16_t>(72);
    for (int i = 0; i < 8; ++i) h.pixdim[i] = f.at<float>(76 + 4 * i);
    h.vox_offset = f.at<float>(108);
    h.scl_slope = f.at<float>(112);
    h.scl_inter = f.at<float>(116);
    h.qform_code = f.at<std::int16_t>(252);
    h.sform_code = f.at<std::int16_t>(254);

    if (h.dim[0] < 1 || h.dim[0] > 7) throw HeaderError("dim[0] is " + std::to_string(h.dim[0]) + " (1 to 7 axes)");
    for (int i = 1; i <= h.dim[0]; ++i)
        if (h.dim[i] < 1) throw HeaderError("dim[" + std::to_string(i) + "] is " + std::to_string(h.dim[i]));
    if (h.dim[0] >= 4 && h.dim[4] > 1)
        throw HeaderError("a 4-D NIfTI (" + std::to_string(h.dim[4]) +
                          " volumes): fovea reads 3-D volumes; split it first (fslsplit, nibabel)");
    for (int i = 5; i <= h.dim[0]; ++i)
        if (h.dim[i] > 1)
            throw HeaderError("a NIfTI with " + std::to_string(h.dim[i]) + " values per voxel (dim[" + std::to_string(i) +
                              "], intent " + std::to_string(h.intent_code) + "): fovea reads scalar volumes only");
    const int bits = datatype_bits(h.datatype);
    if (bits == 0) throw HeaderError("unsupported NIfTI datatype " + std::to_string(h.datatype) + " (scalar integers and floats only)");
    if (h.bitpix != bits)
        throw HeaderError("bitpix " + std::to_string(h.bitpix) + " does not match datatype " + std::to_string(h.datatype));
    if (!std::isfinite(h.vox_offset) || h.vox_offset < 352.0)
        throw HeaderError("bad vox_offset " + text(h.vox_offset) + " (a .nii's data start at byte 352 or later)");
    if (h.vox_offset != std::floor(h.vox_offset)) throw HeaderError("vox_offset " + text(h.vox_offset) + " is not a whole byte");

    // ITK's reader builds both matrices and aborts (a vnl assertion) on a non-finite entry (found by fuzzing).
    for (std::size_t offset : {80u, 84u, 88u, 256u, 260u, 264u, 268u, 272u, 276u})
        if (!std::isfinite(f.at<float>(offset)))
            throw HeaderError("a non-finite number in the header's geometry (byte " + std::to_string(offset) + ")");
    for (std::size_t offset = 280; offset < 328; offset += 4)
        if (!std::isfinite(f.at<float>(offset)))
            throw HeaderError("a non-finite number in the header's sform (byte " + std::to_string(offset) + ")");
    // ITK's reader runs an SVD on these, which takes minutes on values near float's limits (found by fuzzing): a
    // quaternion's (b, c, d) lies in the unit ball, and no grid spans more than 10 km.
    for (std::size_t offset : {256u, 260u, 264u})
        if (std::abs(f.at<float>(offset)) > 1.0f + 1e-6f)
            throw HeaderError("a quaternion component outside [-1, 1] (byte " + std::to_string(offset) + ")");
    for (std::size_t offset : {80u, 84u, 88u, 268u, 272u, 276u})
        if (std::abs(f.at<float>(offset)) > 1e7f)
            throw HeaderError("an absurd spacing or offset in the header's geometry (byte " + std::to_string(offset) + ")");
    for (std::size_t offset = 280; offset < 328; offset += 4)
        if (std::abs(f.at<float>(offset)) > 1e7f)
            throw HeaderError("an absurd value in the header's sform (byte " + std::to_string(offset) + ")");
    const double qfac = h.pixdim[0] < 0 ? -1.0 : 1.0;  // 0 counts as 1 (NIfTI-1 standard)
    const std::array<double, 3> zooms{h.pixdim[1], h.pixdim[2], h.pixdim[3]};
    h.qform = qform_affine(f.at<float>(256), f.at<float>(260), f.at<float>(264), qfac, zooms,
                           {f.at<float>(268), f.at<float>(272), f.at<float>(276)});
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 4; ++j) h.sform[i][j] = f.at<float>(280 + 16 * i + 4 * j);
    return h;
}

std::string data_problem(const std::string& path, const Header& h) {
    double samples = 1.0;
    for (int i = 1; i <= std::min<std::int64_t>(3, h.dim[0]); ++i) samples *= double(h.dim[i]);
    const double needed = h.vox_offset + samples * double(h.bitpix / 8);
    std::error_code ec;
    const double size = double(std::filesystem::file_size(path, ec));
    if (ec) return "cannot read the file size";
    if (!h.gzipped && size < needed) {
        std::ostringstream out;
        out.precision(15);
        out << "truncated sample data: " << (size > h.vox_offset ? size - h.vox_offset : 0.0) << " of "
            << needed - h.vox_offset << " bytes";
        return out.str();
    }
    if (h.gzipped && size * deflate_max_ratio < needed) {
        std::ostringstream out;
        out.precision(15);
        out << "the header declares " << samples << " samples, more than the " << size << " compressed bytes can hold";
        return out.str();
    }
    if (h.gzipped) {
        const double got = gzip_content_bytes(path, std::uint64_t(needed));
        if (got < needed) {
            std::ostringstream out;
            out.precision(15);
            out << "truncated sample data: the compressed stream holds " << std::max(0.0, got - h.vox_offset) << " of "
                << needed - h.vox_offset << " bytes";
            return out.str();
        }
    }
    return {};
}

GeometryChoice choose_geometry(const Header& h) {
    GeometryChoice out;
    const std::array<std::size_t, 3> size{std::size_t(h.dim[1]), std::size_t(h.dim[0] >= 2 ? h.dim[2] : 1),
                                          std::size_t(h.dim[0] >= 3 ? h.dim[3] : 1)};
    const bool qform_ok = h.qform_code > 0 && h.pixdim[1] > 0 && h.pixdim[2] > 0 && h.pixdim[3] > 0;
    if (h.qform_code > 0 && !qform_ok && h.sform_code <= 0)
        throw HeaderError("the qform's pixdim[1..3] are not all positive (" + text(h.pixdim[1]) + ", " + text(h.pixdim[2]) +
                          ", " + text(h.pixdim[3]) + ")");
    if (h.sform_code > 0) {
        const std::string problem = to_geometry(h.sform, size, out.geometry);
        if (problem.empty()) {
            out.source = "sform";
            if (qform_ok) {
                const double apart = corner_distance(h.sform, h.qform, size);
                // float32 quaternions put the corners of a 512-voxel grid within about 1e-3 mm of an exact sform.
                if (apart > 0.01)
                    out.warnings.push_back("its sform and qform disagree by up to " + text(apart) +
                                           " mm over the grid; the sform is used (as nibabel does)");
            }
            return out;
        }
        if (!qform_ok) throw HeaderError("its sform is unusable (" + problem + ") and it has no qform");
        out.warnings.push_back("its sform is unusable (" + problem + "); the qform is used instead");
    }
    if (qform_ok) {
        const std::string problem = to_geometry(h.qform, size, out.geometry);
        if (!problem.empty()) throw HeaderError("its qform is unusable (" + problem + ")");
        out.source = "qform";
        return out;
    }
    // Neither: nibabel's base affine (Analyze's): pixdim zooms, x flipped, the grid's centre at the origin.
    for (int i = 1; i <= 3; ++i)
        if (!(h.pixdim[i] > 0.0) && (i <= h.dim[0]))
            throw HeaderError("no sform or qform, and pixdim[" + std::to_string(i) + "] is " + text(h.pixdim[i]));
    const double zoom[3] = {h.pixdim[1] > 0 ? h.pixdim[1] : 1.0, h.pixdim[2] > 0 ? h.pixdim[2] : 1.0,
                            h.pixdim[3] > 0 ? h.pixdim[3] : 1.0};
    Affine base{};
    for (int i = 0; i < 3; ++i) {
        const double signed_zoom = i == 0 ? -zoom[0] : zoom[i];
        base[i][i] = signed_zoom;
        base[i][3] = -signed_zoom * double(size[i] - 1) / 2.0;
    }
    const std::string problem = to_geometry(base, size, out.geometry);
    if (!problem.empty()) throw HeaderError("unusable pixdim (" + problem + ")");
    out.source = "pixdim";
    out.warnings.push_back("it has neither an sform nor a qform: its grid comes from pixdim alone (x flipped, centred "
                           "on the origin, as nibabel does)");
    return out;
}

bool has_scaling(const Header& h) {
    if (!std::isfinite(h.scl_slope) || h.scl_slope == 0.0) return false;
    const double inter = std::isfinite(h.scl_inter) ? h.scl_inter : 0.0;
    return !(h.scl_slope == 1.0 && inter == 0.0);
}

}  // namespace fovea::io::nifti
