// SPDX-License-Identifier: GPL-3.0-or-later
#include "tools/volume_io/volume_writer.hpp"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <initializer_list>
#include <limits>
#include <memory>
#include <string>
#include <type_traits>
#include <vector>

#include "libresample/parallel_for.hpp"
#include "tools/common/errors.hpp"
#include "tools/common/files.hpp"
#include "tools/volume_io/deflate_codec.hpp"
#include "tools/volume_io/slice_thickness.hpp"

namespace fovea::io {
namespace {

namespace fs = std::filesystem;

enum class Format { nrrd, nhdr, mha, mhd, nii, nii_gz };

Format format_of(const fs::path& path) {
    std::string name = path.filename().string();
    std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    auto ends = [&](const char* s) { return name.size() >= std::strlen(s) && name.compare(name.size() - std::strlen(s), std::string::npos, s) == 0; };
    if (ends(".nii.gz")) return Format::nii_gz;
    if (ends(".nii")) return Format::nii;
    if (ends(".nhdr")) return Format::nhdr;
    if (ends(".mha")) return Format::mha;
    if (ends(".mhd")) return Format::mhd;
    return Format::nrrd;
}

// Shortest text that reads back as the same double (ITK writes 17 digits: 0.80000000000000004).
std::string number_text(double v) {
    if (v == 0.0) return "0";
    char buffer[32];
    const auto result = std::to_chars(buffer, buffer + sizeof buffer, v);
    return std::string(buffer, result.ptr);
}

// ---- the payload: samples as the output type, little-endian, produced a byte range at a time ----

struct Payload {
    const float* samples = nullptr;
    std::size_t count = 0;
    PixelType type = PixelType::float32;
    std::size_t element_bytes = 4;
    std::atomic<std::size_t> clamped{0};

    std::size_t bytes() const { return count * element_bytes; }

    template <class T>
    std::size_t convert(std::size_t first, std::size_t count, unsigned char* dest) const {
        const float* in = samples + first;
        if constexpr (std::is_same_v<T, float>) {
            std::memcpy(dest, in, count * sizeof(float));
            return 0;
        } else if constexpr (std::is_floating_point_v<T>) {
            for (std::size_t i = 0; i < count; ++i) {
                const T v = T(in[i]);
                std::memcpy(dest + i * sizeof(T), &v, sizeof(T));
            }
            return 0;
        } else if constexpr (sizeof(T) <= 2) {
            // The common case (int16 CT, uint8 masks) in float, branch-free so that it vectorises: round half to
            // even by adding and taking away 1.5 * 2^23 (exact below 2^22, beyond which every value is clamped).
            constexpr float lo = float(std::numeric_limits<T>::min()), hi = float(std::numeric_limits<T>::max());
            constexpr float magic = 12582912.0f;
            T* out = reinterpret_cast<T*>(dest);  // chunk buffers from operator new, offsets whole samples
            std::size_t clamped_here = 0;
            // Counted in 32-bit lanes per block of 2^20: a size_t count made the vector loop widen every lane
            // to 64 bits (half the speed).
            for (std::size_t first = 0; first < count; first += std::size_t(1) << 20) {
                const std::size_t last = std::min(count, first + (std::size_t(1) << 20));
                std::uint32_t block_clamped = 0;
                for (std::size_t i = first; i < last; ++i) {
                    const float r = (in[i] + magic) - magic;
                    const float c = r < lo ? lo : (r > hi ? hi : r);
                    const bool finite = r == r;
                    block_clamped += std::uint32_t(!(finite && c == r));
                    out[i] = T(finite ? c : 0.0f);
                }
                clamped_here += block_clamped;
            }
            return clamped_here;
        } else if constexpr (sizeof(T) <= 4) {
            // Round half to even by adding and taking away 1.5 * 2^52 in double (exact below 2^51, far beyond any
            // 32-bit type's range, and unlike std::nearbyint it vectorises: int16 output 0.7 -> GB/s).
            constexpr double lo = double(std::numeric_limits<T>::min()), hi = double(std::numeric_limits<T>::max());
            constexpr double magic = 6755399441055744.0;
            std::size_t clamped_here = 0;
            for (std::size_t i = 0; i < count; ++i) {
                const double x = double(in[i]);
                const bool big = !(std::abs(x) < 1e15);  // and NaN
                double r = big ? x : (x + magic) - magic;
                const bool outside = !(r >= lo && r <= hi);
                clamped_here += outside;
                r = r != r ? 0.0 : (r < lo ? lo : (r > hi ? hi : r));
                const T v = T(r);
                std::memcpy(dest + i * sizeof(T), &v, sizeof(T));
            }
            return clamped_here;
        } else {
            constexpr double lo = double(std::numeric_limits<T>::min()), hi = double(std::numeric_limits<T>::max());
            std::size_t clamped_here = 0;
            for (std::size_t i = 0; i < count; ++i) {
                const double x = std::nearbyint(double(in[i]));
                T v = 0;
                // hi is 2^63 or 2^64 in double: one beyond the type's largest value.
                if (std::isnan(x) || x < lo || x >= hi)
                    ++clamped_here, v = std::isnan(x) ? T(0) : x < lo ? std::numeric_limits<T>::min() : std::numeric_limits<T>::max();
                else
                    v = T(x);
                std::memcpy(dest + i * sizeof(T), &v, sizeof(T));
            }
            return clamped_here;
        }
    }

    std::size_t convert_elements(std::size_t first, std::size_t count, unsigned char* dest) const {
        switch (type) {
            case PixelType::uint8: return convert<std::uint8_t>(first, count, dest);
            case PixelType::int8: return convert<std::int8_t>(first, count, dest);
            case PixelType::uint16: return convert<std::uint16_t>(first, count, dest);
            case PixelType::int16: return convert<std::int16_t>(first, count, dest);
            case PixelType::uint32: return convert<std::uint32_t>(first, count, dest);
            case PixelType::int32: return convert<std::int32_t>(first, count, dest);
            case PixelType::uint64: return convert<std::uint64_t>(first, count, dest);
            case PixelType::int64: return convert<std::int64_t>(first, count, dest);
            case PixelType::float32: return convert<float>(first, count, dest);
            case PixelType::float64: return convert<double>(first, count, dest);
        }
        return 0;
    }

    // Bytes [offset, offset + n) of the payload. A sample split between two ranges is converted for both and
    // counted (if clamped) by the range it starts in.
    void produce(std::size_t offset, std::size_t n, unsigned char* dest) {
        const std::size_t es = element_bytes;
        std::size_t element = offset / es, clamped_here = 0;
        unsigned char one[8];
        if (const std::size_t head = offset % es; head != 0 && n > 0) {
            convert_elements(element, 1, one);
            const std::size_t take = std::min(es - head, n);
            std::memcpy(dest, one + head, take);
            dest += take;
            n -= take;
            ++element;
        }
        const std::size_t whole = n / es;
        clamped_here += convert_elements(element, whole, dest);
        dest += whole * es;
        n -= whole * es;
        element += whole;
        if (n > 0) {
            clamped_here += convert_elements(element, 1, one);
            std::memcpy(dest, one, n);
        }
        clamped += clamped_here;
    }
};

// ---- files ----

class OutputFile {
public:
    OutputFile(const fs::path& path, const std::string& shown_name) : shown_(shown_name) {
        file_.reset(std::fopen(path.c_str(), "wb"));
        if (!file_) throw InputError(shown_, "cannot create the output file: " + std::string(std::strerror(errno)));
        std::setvbuf(file_.get(), nullptr, _IOFBF, std::size_t(1) << 20);
    }
    void write(const void* data, std::size_t bytes) {
        errno = 0;
        if (bytes > 0 && std::fwrite(data, 1, bytes, file_.get()) != bytes) fail();
    }
    void write(const std::string& text) { write(text.data(), text.size()); }
    long position() {
        const long at = std::ftell(file_.get());
        if (at < 0) fail();
        return at;
    }
    void seek(long offset) {
        if (std::fseek(file_.get(), offset, SEEK_SET) != 0) fail();
    }
    void close() {
        errno = 0;
        std::FILE* f = file_.release();
        if (std::fflush(f) != 0) {
            std::fclose(f);
            fail();
        }
        if (std::fclose(f) != 0) fail();
    }

private:
    [[noreturn]] void fail() const {
        if (errno == ENOSPC) throw InputError(shown_, "write failed: no space left on the device");
        if (errno == EFBIG) throw InputError(shown_, "write failed: the file would exceed the file-size limit (ulimit -f)");
        if (errno == EDQUOT) throw InputError(shown_, "write failed: disk quota exceeded");
        throw InputError(shown_, "write failed: " + std::string(errno ? std::strerror(errno) : "I/O error"));
    }
    std::string shown_;
    files::UniqueFile file_;
};

// The payload (after `prefix`, NIfTI's header inside its gzip stream), raw or deflated, onto `out`.
// Returns the bytes written.
std::uint64_t write_payload(OutputFile& out, Payload& payload, const std::string& prefix, const WriteOptions& options,
                            deflate::Wrapper wrapper) {
    const std::size_t total = prefix.size() + payload.bytes();
    auto produce = [&](std::size_t offset, std::size_t n, unsigned char* dest) {
        if (offset < prefix.size()) {
            const std::size_t take = std::min(n, prefix.size() - offset);
            std::memcpy(dest, prefix.data() + offset, take);
            offset += take;
            dest += take;
            n -= take;
        }
        if (n > 0) payload.produce(offset - prefix.size(), n, dest);
    };
    if (options.compress) {
        const long start = out.position();
        const deflate::CompressResult packed = deflate::compress(
            total, produce, [&](const unsigned char* d, std::size_t n) { out.write(d, n); }, wrapper, options.compress_level,
            options.threads);
        if (packed.index_offset > 0) {  // the chunk index, known only now (deflate_codec.hpp)
            const long end = out.position();
            out.seek(start + long(packed.index_offset));
            out.write(packed.index.data(), packed.index.size());
            out.seek(end);
        }
        return packed.bytes;
    }
    out.write(prefix);
    if (payload.type == PixelType::float32) {
        out.write(payload.samples, payload.bytes());
        return total;
    }
    // Typed: a few MiB at a time, converted on every thread. (Converting the next block while writing this one
    // measured no faster on 2 cores: 41 against 42 ms for 56 MB of int16.)
    constexpr std::size_t block = std::size_t(8) << 20;
    std::vector<unsigned char> buffer(std::min(block, payload.bytes()));
    for (std::size_t offset = 0; offset < payload.bytes(); offset += block) {
        const std::size_t n = std::min(block, payload.bytes() - offset);
        const std::size_t parts = std::max(1, options.threads);
        parallel_for(parts, options.threads, [&](std::size_t p) {
            const std::size_t begin = n * p / parts, end = n * (p + 1) / parts;
            if (end > begin) payload.produce(offset + begin, end - begin, buffer.data() + begin);
        });
        out.write(buffer.data(), n);
    }
    return total;
}

// ---- NRRD ----

const char* nrrd_type_name(PixelType t) {
    switch (t) {
        case PixelType::uint8: return "unsigned char";
        case PixelType::int8: return "signed char";
        case PixelType::uint16: return "unsigned short";
        case PixelType::int16: return "short";
        case PixelType::uint32: return "unsigned int";
        case PixelType::int32: return "int";
        case PixelType::uint64: return "unsigned long long int";
        case PixelType::int64: return "long long int";
        case PixelType::float32: return "float";
        case PixelType::float64: return "double";
    }
    return "float";
}

// teem's escapes for key/value pairs: the value is one line.
std::string nrrd_escaped(const std::string& text) {
    std::string out;
    for (char c : text) {
        if (c == '\\') out += "\\\\";
        else if (c == '\n') out += "\\n";
        else if (c != '\r') out += c;
    }
    return out;
}

// The numbers with `separator` between them. (Built by appending: gcc 12 at -O3 warns falsely (-Wrestrict) on
// "literal" + std::string.)
std::string numbers_text(std::initializer_list<double> values, const char* separator) {
    std::string out;
    for (double v : values) {
        if (!out.empty()) out.append(separator);
        out.append(number_text(v));
    }
    return out;
}

std::string vector_text(const Vec3& v) {
    std::string out("(");
    out.append(numbers_text({v[0], v[1], v[2]}, ",")).append(")");
    return out;
}

// The `thicknesses` field from the metadata's slice thicknesses (slice_thickness.hpp), nan where an axis has
// none; empty when no axis has one. A vector volume's component axis comes first and has none.
std::string thicknesses_field(const Metadata& metadata, bool vector) {
    std::string field("thicknesses:");
    if (vector) field.append(" nan");
    bool any = false;
    for (int a = 0; a < 3; ++a) {
        const std::optional<double> t = slice_thickness(metadata, a);
        field.append(" ").append(t ? number_text(*t) : std::string("nan"));
        any = any || t.has_value();
    }
    return any ? field.append("\n") : std::string();
}

// components > 1: a vector volume, the components as NRRD's first (fastest) axis, of kind "vector".
std::string nrrd_header(const Geometry& g, int components, const Metadata& metadata, PixelType type, bool compress,
                        const std::string& data_file) {
    const bool vector = components > 1;
    std::string h = "NRRD0004\n# Complete NRRD file format specification at:\n# http://teem.sourceforge.net/nrrd/format.html\n";
    h += "type: " + std::string(nrrd_type_name(type)) + "\ndimension: " + (vector ? "4" : "3") + "\nspace: left-posterior-superior\n";
    h += "sizes: " + (vector ? std::to_string(components) + " " : std::string()) + std::to_string(g.size[0]) + " " +
         std::to_string(g.size[1]) + " " + std::to_string(g.size[2]) + "\n";
    h += vector ? "space directions: none" : "space directions:";
    for (int a = 0; a < 3; ++a) h.append(" ").append(vector_text(g.spacing[a] * column(g.direction, a)));
    h += vector ? "\nkinds: vector domain domain domain\nendian: little\n" : "\nkinds: domain domain domain\nendian: little\n";
    h += std::string("encoding: ") + (compress ? "gzip" : "raw") + "\n";
    h.append("space origin: ").append(vector_text(g.origin)).append("\n");
    if (const std::string t = thicknesses_field(metadata, vector); !t.empty()) h += t;
    if (!data_file.empty()) h += "data file: " + data_file + "\n";
    for (const auto& [key, value] : metadata) {
        if (is_slice_thickness_key(key)) continue;  // a field of its own (above)
        // teem cannot read a key holding ":=" or a line break back; such a key is not a NRRD key.
        if (key.empty() || key.find(":=") != std::string::npos || key.find_first_of("\r\n") != std::string::npos) continue;
        h += key + ":=" + nrrd_escaped(value) + "\n";
    }
    return h + "\n";
}

// ---- MetaImage ----

const char* metaimage_type_name(PixelType t) {
    switch (t) {
        case PixelType::uint8: return "MET_UCHAR";
        case PixelType::int8: return "MET_CHAR";
        case PixelType::uint16: return "MET_USHORT";
        case PixelType::int16: return "MET_SHORT";
        case PixelType::uint32: return "MET_UINT";
        case PixelType::int32: return "MET_INT";
        case PixelType::uint64: return "MET_ULONG_LONG";
        case PixelType::int64: return "MET_LONG_LONG";
        case PixelType::float32: return "MET_FLOAT";
        case PixelType::float64: return "MET_DOUBLE";
    }
    return "MET_FLOAT";
}

// ITK's letters: each axis named by the side it comes from (identity is RAI in LPS).
std::string anatomical_orientation(const Mat3& d) {
    std::string out;
    for (int a = 0; a < 3; ++a) {
        const Vec3 axis = column(d, a);
        int best = 0;
        for (int r = 1; r < 3; ++r)
            if (std::abs(axis[r]) > std::abs(axis[best])) best = r;
        static const char from_positive[] = {'R', 'A', 'I'}, from_negative[] = {'L', 'P', 'S'};
        out += axis[best] > 0 ? from_positive[best] : from_negative[best];
    }
    return out;
}

bool metaimage_reserved(const std::string& key) {
    static const char* reserved[] = {"ObjectType", "NDims", "BinaryData", "BinaryDataByteOrderMSB", "ElementByteOrderMSB",
                                     "CompressedData", "CompressedDataSize", "TransformMatrix", "Offset", "Origin", "Position",
                                     "Rotation", "Orientation", "CenterOfRotation", "AnatomicalOrientation", "ElementSpacing",
                                     "DimSize", "ElementType", "ElementDataFile", "HeaderSize", "ElementNumberOfChannels",
                                     "ElementSize", "ElementNBits", "ElementMin", "ElementMax"};
    for (const char* r : reserved)
        if (key == r) return true;
    return false;
}

// `size_field`: the CompressedDataSize line's value, already formatted (empty when not compressed).
std::string metaimage_header(const Geometry& g, int components, const Metadata& metadata, PixelType type, bool compress,
                             const std::string& size_field, const std::string& data_file) {
    std::string h = "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\n";
    h += std::string("CompressedData = ") + (compress ? "True" : "False") + "\n";
    if (compress) h += "CompressedDataSize = " + size_field + "\n";
    const Mat3& d = g.direction;
    h.append("TransformMatrix = ")
        .append(numbers_text({d[0][0], d[1][0], d[2][0], d[0][1], d[1][1], d[2][1], d[0][2], d[1][2], d[2][2]}, " "));
    h.append("\nOffset = ").append(numbers_text({g.origin[0], g.origin[1], g.origin[2]}, " "));
    h.append("\nCenterOfRotation = 0 0 0\nAnatomicalOrientation = ").append(anatomical_orientation(d));
    h.append("\nElementSpacing = ").append(numbers_text({g.spacing[0], g.spacing[1], g.spacing[2]}, " ")).append("\n");
    for (const auto& [key, value] : metadata) {
        // fovea's MetaImage reader (and MetaIO) take a line as "Key = value": keys are single words here.
        // MetaImage has no field for a slice thickness.
        if (key.empty() || metaimage_reserved(key) || is_slice_thickness_key(key) ||
            key.find_first_of(" \t=\r\n") != std::string::npos)
            continue;
        std::string one_line = value;
        std::replace(one_line.begin(), one_line.end(), '\n', ' ');
        one_line.erase(std::remove(one_line.begin(), one_line.end(), '\r'), one_line.end());
        if (key.size() + one_line.size() + 3 > 250) continue;  // longer lines are refused on reading (metaimage_header.hpp)
        h += key + " = " + one_line + "\n";
    }
    h += "DimSize = " + std::to_string(g.size[0]) + " " + std::to_string(g.size[1]) + " " + std::to_string(g.size[2]);
    if (components > 1) h += "\nElementNumberOfChannels = " + std::to_string(components);
    h += "\nElementType = " + std::string(metaimage_type_name(type)) + "\nElementDataFile = " + data_file + "\n";
    return h;
}

// ---- NIfTI-1 ----

int nifti_datatype(PixelType t) {
    switch (t) {
        case PixelType::uint8: return 2;
        case PixelType::int16: return 4;
        case PixelType::int32: return 8;
        case PixelType::float32: return 16;
        case PixelType::float64: return 64;
        case PixelType::int8: return 256;
        case PixelType::uint16: return 512;
        case PixelType::uint32: return 768;
        case PixelType::int64: return 1024;
        case PixelType::uint64: return 1280;
    }
    return 16;
}

// The nearest rotation to m (polar decomposition by Newton's iteration), for the qform of a sheared grid.
Mat3 nearest_rotation(Mat3 m) {
    for (int i = 0; i < 30; ++i) {
        const Mat3 inv_t = transpose(inverse(m));
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) m[r][c] = 0.5 * (m[r][c] + inv_t[r][c]);
    }
    return m;
}

// NIfTI's quaternion of a proper rotation (nifti1_io's nifti_mat44_to_quatern).
std::array<double, 3> quaternion_bcd(const Mat3& r) {
    double a = r[0][0] + r[1][1] + r[2][2] + 1.0, b, c, d;
    if (a > 0.5) {
        a = 0.5 * std::sqrt(a);
        b = 0.25 * (r[2][1] - r[1][2]) / a;
        c = 0.25 * (r[0][2] - r[2][0]) / a;
        d = 0.25 * (r[1][0] - r[0][1]) / a;
    } else {
        const double xd = 1.0 + r[0][0] - (r[1][1] + r[2][2]), yd = 1.0 + r[1][1] - (r[0][0] + r[2][2]),
                     zd = 1.0 + r[2][2] - (r[0][0] + r[1][1]);
        if (xd > 1.0) {
            b = 0.5 * std::sqrt(xd);
            c = 0.25 * (r[0][1] + r[1][0]) / b;
            d = 0.25 * (r[0][2] + r[2][0]) / b;
            a = 0.25 * (r[2][1] - r[1][2]) / b;
        } else if (yd > 1.0) {
            c = 0.5 * std::sqrt(yd);
            b = 0.25 * (r[0][1] + r[1][0]) / c;
            d = 0.25 * (r[1][2] + r[2][1]) / c;
            a = 0.25 * (r[0][2] - r[2][0]) / c;
        } else {
            d = 0.5 * std::sqrt(zd);
            b = 0.25 * (r[0][2] + r[2][0]) / d;
            c = 0.25 * (r[1][2] + r[2][1]) / d;
            a = 0.25 * (r[1][0] - r[0][1]) / d;
        }
        if (a < 0.0) b = -b, c = -c, d = -d;
    }
    return {b, c, d};
}

template <class T>
void put(std::string& h, std::size_t offset, T value) {
    std::memcpy(h.data() + offset, &value, sizeof(T));
}

// 348 bytes of header and 4 of "no extensions": the samples start at 352.
std::string nifti_header(const Geometry& g, const Metadata& metadata, PixelType type, std::size_t element_bytes) {
    std::string h(352, '\0');
    put<std::int32_t>(h, 0, 348);
    const std::int16_t dims[8] = {3, std::int16_t(g.size[0]), std::int16_t(g.size[1]), std::int16_t(g.size[2]), 1, 1, 1, 1};
    for (int i = 0; i < 8; ++i) put<std::int16_t>(h, 40 + 2 * i, dims[i]);
    put<std::int16_t>(h, 70, std::int16_t(nifti_datatype(type)));
    put<std::int16_t>(h, 72, std::int16_t(8 * element_bytes));
    // RAS = diag(-1, -1, 1) LPS.
    Mat3 ras = g.direction;
    for (int c = 0; c < 3; ++c) ras[0][c] = -ras[0][c], ras[1][c] = -ras[1][c];
    Mat3 rotation = nearest_rotation(ras);
    double qfac = 1.0;
    if (determinant(rotation) < 0) {
        qfac = -1.0;
        for (int r = 0; r < 3; ++r) rotation[r][2] = -rotation[r][2];
    }
    const float pixdim[8] = {float(qfac), float(g.spacing[0]), float(g.spacing[1]), float(g.spacing[2]), 1, 1, 1, 1};
    for (int i = 0; i < 8; ++i) put<float>(h, 76 + 4 * i, pixdim[i]);
    put<float>(h, 108, 352.0f);  // vox_offset
    put<float>(h, 112, 1.0f);    // scl_slope, scl_inter: none
    put<float>(h, 116, 0.0f);
    put<char>(h, 123, char(2));  // xyzt_units: mm
    auto text_field = [&](const char* key, std::size_t offset, std::size_t length) {
        if (const auto it = metadata.find(key); it != metadata.end())
            std::memcpy(h.data() + offset, it->second.data(), std::min(length - 1, it->second.size()));
    };
    text_field("descrip", 148, 80);
    text_field("aux_file", 228, 24);
    text_field("intent_name", 328, 16);
    put<std::int16_t>(h, 252, 1);  // qform_code, sform_code: scanner
    put<std::int16_t>(h, 254, 1);
    const auto bcd = quaternion_bcd(rotation);
    const Vec3 ras_origin{-g.origin[0], -g.origin[1], g.origin[2]};
    for (int i = 0; i < 3; ++i) put<float>(h, 256 + 4 * i, float(bcd[i]));
    for (int i = 0; i < 3; ++i) put<float>(h, 268 + 4 * i, float(ras_origin[i]));
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) put<float>(h, 280 + 16 * r + 4 * c, float(ras[r][c] * g.spacing[c]));
        put<float>(h, 280 + 16 * r + 12, float(ras_origin[r]));
    }
    std::memcpy(h.data() + 344, "n+1", 4);
    return h;
}

// The detached data file's name beside the header: ITK's names.
std::string data_file_name(const fs::path& header, Format format, bool compress) {
    const std::string stem = header.stem().string();
    if (format == Format::nhdr) return stem + (compress ? ".raw.gz" : ".raw");
    return stem + (compress ? ".zraw" : ".raw");
}

std::string digits_padded(std::uint64_t value, std::size_t width) {
    std::string text = std::to_string(value);
    return text.size() >= width ? text : std::string(width - text.size(), '0') + text;
}

}  // namespace

namespace {

std::size_t write_file(const float* samples, const Geometry& geometry, int components, const Metadata& metadata,
                       const fs::path& path, const std::string& shown_name, const WriteOptions& options) {
    Payload payload;
    payload.samples = samples;
    payload.count = geometry.voxel_count() * std::size_t(components);
    payload.type = options.type;
    payload.element_bytes = pixel_type_bytes(options.type);
    const Format format = format_of(path);
    if ((format == Format::nii || format == Format::nii_gz) && components > 1)
        throw std::logic_error("write_vector_volume_file: NIfTI vector volumes are not written");
    if ((format == Format::nii || format == Format::nii_gz) && std::max({geometry.size[0], geometry.size[1], geometry.size[2]}) > 32767)
        throw InputError(shown_name, "NIfTI-1 holds at most 32767 samples per axis");
    switch (format) {
        case Format::nrrd: {
            OutputFile out(path, shown_name);
            out.write(nrrd_header(geometry, components, metadata, options.type, options.compress, ""));
            write_payload(out, payload, "", options, deflate::Wrapper::gzip);
            out.close();
            break;
        }
        case Format::nhdr: {
            const std::string data_name = data_file_name(path, format, options.compress);
            OutputFile data(path.parent_path() / data_name, shown_name);
            write_payload(data, payload, "", options, deflate::Wrapper::gzip);
            data.close();
            OutputFile out(path, shown_name);
            out.write(nrrd_header(geometry, components, metadata, options.type, options.compress, data_name));
            out.close();
            break;
        }
        case Format::mha: {
            OutputFile out(path, shown_name);
            if (!options.compress) {
                out.write(metaimage_header(geometry, components, metadata, options.type, false, "", "LOCAL"));
                write_payload(out, payload, "", options, deflate::Wrapper::zlib);
            } else {
                // The header states the compressed size before the data: the field is written as wide as the
                // largest size possible and filled in afterwards, with leading zeros if the data came out shorter.
                const std::size_t width = std::to_string(deflate::compressed_bound(payload.bytes(), deflate::Wrapper::zlib)).size();
                const std::string header = metaimage_header(geometry, components, metadata, options.type, true, std::string(width, '0'), "LOCAL");
                out.write(header);
                const std::uint64_t packed = write_payload(out, payload, "", options, deflate::Wrapper::zlib);
                out.seek(long(header.find("CompressedDataSize = ") + std::strlen("CompressedDataSize = ")));
                out.write(digits_padded(packed, width));
            }
            out.close();
            break;
        }
        case Format::mhd: {
            const std::string data_name = data_file_name(path, format, options.compress);
            OutputFile data(path.parent_path() / data_name, shown_name);
            const std::uint64_t packed = write_payload(data, payload, "", options, deflate::Wrapper::zlib);
            data.close();
            OutputFile out(path, shown_name);
            out.write(metaimage_header(geometry, components, metadata, options.type, options.compress, std::to_string(packed), data_name));
            out.close();
            break;
        }
        case Format::nii:
        case Format::nii_gz: {
            WriteOptions nifti_options = options;
            nifti_options.compress = format == Format::nii_gz;  // the name says it, as for every NIfTI tool
            OutputFile out(path, shown_name);
            write_payload(out, payload, nifti_header(geometry, metadata, options.type, payload.element_bytes), nifti_options,
                          deflate::Wrapper::gzip);
            out.close();
            break;
        }
    }
    return payload.clamped.load();
}

}  // namespace

std::size_t write_volume_file(const Volume& volume, const Metadata& metadata, const fs::path& path, const std::string& shown_name,
                              const WriteOptions& options) {
    return write_file(volume.samples.data(), volume.geometry, 1, metadata, path, shown_name, options);
}

void write_vector_volume_file(const float* components, int count, const Geometry& geometry, const Metadata& metadata,
                              const fs::path& path, const std::string& shown_name, const WriteOptions& options) {
    write_file(components, geometry, count, metadata, path, shown_name, options);
}

}  // namespace fovea::io
