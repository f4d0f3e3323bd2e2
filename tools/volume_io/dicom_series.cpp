// SPDX-License-Identifier: GPL-3.0-or-later
#include "tools/volume_io/dicom_series.hpp"
#include "tools/common/counted.hpp"

#include <itkGDCMImageIO.h>
#include <itkGDCMSeriesFileNames.h>
#include <itkImage.h>
#include <itkImageSeriesReader.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <numeric>
#include <optional>
#include <sstream>

#include "tools/common/errors.hpp"
#include "tools/volume_io/itk_readers.hpp"
#include "tools/volume_io/library_chatter.hpp"

namespace fovea::io::dicom {
namespace {

constexpr double pi = 3.14159265358979323846;

std::string trimmed(std::string s) {
    s.erase(0, s.find_first_not_of(" \t\r\n"));
    s.erase(s.find_last_not_of(" \t\r\n\0") + 1);
    while (!s.empty() && s.back() == '\0') s.pop_back();
    return s;
}

// "a\b\c" -> numbers; empty when a value is not a number.
std::vector<double> numbers(const std::string& text) {
    std::vector<double> out;
    std::stringstream in(text);
    for (std::string item; std::getline(in, item, '\\');) {
        item = trimmed(item);
        char* end = nullptr;
        const double v = std::strtod(item.c_str(), &end);
        if (item.empty() || end != item.c_str() + item.size() || !std::isfinite(v)) return {};
        out.push_back(v);
    }
    return out;
}

std::string short_text(double v) {
    std::ostringstream out;
    out.precision(4);
    out << v;
    return out.str();
}



// (0002,0010) from a Part 10 file's meta group (explicit VR little endian after "DICM" at byte 128), which
// GDCMImageIO's dictionary leaves out; empty when the file has no such header.
std::string transfer_syntax_of(const std::string& file) {
    std::ifstream in(file, std::ios::binary);
    char magic[4];
    if (!in.seekg(128) || !in.read(magic, 4) || std::string(magic, 4) != "DICM") return {};
    for (int n = 0; n < 64; ++n) {
        unsigned char e[8];
        if (!in.read(reinterpret_cast<char*>(e), 8)) return {};
        const unsigned group = e[0] | e[1] << 8, element = e[2] | e[3] << 8;
        if (group != 0x0002) return {};
        const std::string vr(reinterpret_cast<char*>(e + 4), 2);
        std::uint32_t length = e[6] | e[7] << 8;
        if (vr == "OB" || vr == "OW" || vr == "OF" || vr == "SQ" || vr == "UT" || vr == "UN") {
            unsigned char l[4];
            if (!in.read(reinterpret_cast<char*>(l), 4)) return {};
            length = std::uint32_t(l[0]) | std::uint32_t(l[1]) << 8 | std::uint32_t(l[2]) << 16 | std::uint32_t(l[3]) << 24;
        }
        if (length > 4096) return {};
        std::string value(length, '\0');
        if (!in.read(value.data(), length)) return {};
        if (element == 0x0010) return trimmed(value);
    }
    return {};
}

struct SliceHeader {
    std::string file;
    std::optional<PixelType> pixel_type;
    Vec3 position{}, row{}, column{};
    double spacing_row = 0, spacing_column = 0;  // PixelSpacing: between rows, between columns
    std::size_t rows = 0, columns = 0;
    int frames = 1;
    double thickness = 0.0;
    double along = 0.0;  // position on the slice normal
};

SliceHeader read_slice_header(const std::string& folder, const std::string& file) {
    auto io = itk::GDCMImageIO::New();
    io->SetFileName(file);
    try {
        io->ReadImageInformation();
    } catch (const itk::ExceptionObject& e) {
        throw InputError(folder, file + ": not a readable DICOM image (" + itk_reason(e) + ")");
    }
    const auto tag = [&](const char* key) {
        std::string v;
        return io->GetValueFromTag(key, v) ? trimmed(v) : std::string();
    };
    SliceHeader h;
    h.file = file;
    h.pixel_type = pixel_type_of(io->GetComponentType());
    if (io->GetNumberOfComponents() != 1) throw InputError(folder, file + ": not a scalar (grey-level) image");
    const std::vector<double> ipp = numbers(tag("0020|0032")), iop = numbers(tag("0020|0037")),
                              ps = numbers(tag("0028|0030"));
    if (ipp.size() != 3) throw InputError(folder, file + ": no usable ImagePositionPatient (0020,0032)");
    if (iop.size() != 6) throw InputError(folder, file + ": no usable ImageOrientationPatient (0020,0037)");
    if (ps.size() != 2 || !(ps[0] > 0) || !(ps[1] > 0)) throw InputError(folder, file + ": no usable PixelSpacing (0028,0030)");
    for (int i = 0; i < 3; ++i) h.position[i] = ipp[i], h.row[i] = iop[i], h.column[i] = iop[3 + i];
    h.spacing_row = ps[0], h.spacing_column = ps[1];
    h.rows = io->GetDimensions(1), h.columns = io->GetDimensions(0);
    const std::vector<double> frames = numbers(tag("0028|0008"));
    h.frames = frames.empty() ? 1 : int(frames[0]);
    if (io->GetNumberOfDimensions() > 2 && io->GetDimensions(2) > 1) h.frames = std::max<int>(h.frames, int(io->GetDimensions(2)));
    const std::vector<double> thickness = numbers(tag("0018|0050"));
    h.thickness = thickness.empty() ? 0.0 : thickness[0];
    // GDCM reads a short uncompressed pixel buffer without complaint (the rest is left as it was): a file of an
    // uncompressed transfer syntax must at least hold its pixels.
    const std::string syntax = transfer_syntax_of(file);
    const std::vector<double> bits = numbers(tag("0028|0100"));
    if ((syntax == "1.2.840.10008.1.2" || syntax == "1.2.840.10008.1.2.1" || syntax == "1.2.840.10008.1.2.2") &&
        !bits.empty()) {
        std::error_code ec;
        const double size = double(std::filesystem::file_size(file, ec));
        const double pixels = double(h.rows) * double(h.columns) * double(h.frames) * bits[0] / 8.0;
        if (!ec && size < pixels)
            throw InputError(folder, file + ": a short pixel buffer (the file has " + std::to_string(std::uintmax_t(size)) +
                                         " bytes for " + std::to_string(std::uintmax_t(pixels)) + " bytes of pixels)");
    }
    return h;
}

// The largest distance of a slice from its place on the uniform grid of `step` from the first slice.
double worst_offset(const std::vector<SliceHeader>& sorted, double step) {
    double worst = 0.0;
    for (std::size_t i = 0; i < sorted.size(); ++i)
        worst = std::max(worst, std::abs(sorted[i].along - sorted.front().along - double(i) * step));
    return worst;
}

Vec3 cross(const Vec3& a, const Vec3& b) {
    return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double dot3(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

itk::GDCMSeriesFileNames::Pointer series_names(const std::string& folder) {
    auto names = itk::GDCMSeriesFileNames::New();
    names->SetUseSeriesDetails(false);  // every file of a SeriesInstanceUID together: the checks below say what is mixed
    names->SetRecursive(false);
    names->SetDirectory(folder);
    return names;
}

}  // namespace

std::vector<SeriesSummary> list_series(const std::string& folder) {
    LibraryChatter quiet;  // GDCM prints to std::cerr and std::cout
    std::vector<SeriesSummary> out;
    try {
        auto names = series_names(folder);
        for (const std::string& uid : names->GetSeriesUIDs()) {
            SeriesSummary s;
            s.uid = trimmed(uid);
            const auto files = names->GetFileNames(uid);
            s.files = files.size();
            if (!files.empty()) {
                auto io = itk::GDCMImageIO::New();
                io->SetFileName(files.front());
                try {
                    io->ReadImageInformation();
                    std::string d;
                    if (io->GetValueFromTag("0008|103e", d)) s.description = trimmed(d);
                } catch (const itk::ExceptionObject&) {
                }
            }
            out.push_back(s);
        }
    } catch (const itk::ExceptionObject& e) {
        throw InputError(folder, "cannot list the DICOM series: " + itk_reason(e));
    }
    return out;
}

Series open_series(const std::string& folder, const std::string& uid) {
    const std::vector<SeriesSummary> all = list_series(folder);
    if (all.empty()) throw InputError(folder, "a folder with no DICOM images (fovea reads a folder as one DICOM series)");
    const SeriesSummary* chosen = nullptr;
    if (!uid.empty()) {
        for (const SeriesSummary& s : all)
            if (s.uid == uid) chosen = &s;
        if (!chosen) throw InputError(folder, "no series " + uid + " here (--series)");
    } else if (all.size() == 1) {
        chosen = &all.front();
    } else {
        std::string list;
        for (const SeriesSummary& s : all)
            list += (list.empty() ? "" : "; ") + s.uid + " (" + counted(s.files, "file") +
                    (s.description.empty() ? "" : ", \"" + s.description + "\"") + ")";
        throw InputError(folder, std::to_string(all.size()) + " DICOM series; choose one with --series UID: " + list);
    }
    LibraryChatter quiet;  // GDCM prints to std::cerr and std::cout
    std::vector<SliceHeader> slices;
    const auto names = series_names(folder);  // owns the file lists
    for (const std::string& uid_as_listed : names->GetSeriesUIDs())
        if (trimmed(uid_as_listed) == chosen->uid)
            for (const std::string& f : names->GetFileNames(uid_as_listed)) slices.push_back(read_slice_header(folder, f));
    if (slices.empty()) throw InputError(folder, "series " + chosen->uid + " lists no files");

    const SliceHeader& first = slices.front();
    for (const SliceHeader& s : slices) {
        if (s.frames > 1)
            throw InputError(folder, s.file + ": a multi-frame (enhanced) DICOM file with " + std::to_string(s.frames) +
                                         " frames: not supported (dcm2niix converts them)");
        if (s.rows != first.rows || s.columns != first.columns)
            throw InputError(folder, "mixed image sizes in the series: " + std::to_string(first.columns) + "x" +
                                         std::to_string(first.rows) + " and " + std::to_string(s.columns) + "x" +
                                         std::to_string(s.rows) + " (" + s.file + ")");
        double diff = 0.0;
        for (int i = 0; i < 3; ++i) diff = std::max({diff, std::abs(s.row[i] - first.row[i]), std::abs(s.column[i] - first.column[i])});
        if (diff > 1e-4) throw InputError(folder, "mixed slice orientations in the series (" + s.file + ")");
        if (std::abs(s.spacing_row - first.spacing_row) > 1e-4 * first.spacing_row ||
            std::abs(s.spacing_column - first.spacing_column) > 1e-4 * first.spacing_column)
            throw InputError(folder, "mixed pixel spacings in the series (" + s.file + ")");
    }
    Vec3 normal = cross(first.row, first.column);
    const double length = std::sqrt(dot3(normal, normal));
    if (!(length > 0.5)) throw InputError(folder, "ImageOrientationPatient's row and column directions are not perpendicular unit vectors");
    for (double& v : normal) v /= length;
    for (SliceHeader& s : slices) s.along = dot3(s.position, normal);
    // Along the normal, never by file name or InstanceNumber; the file name breaks exact ties only for order.
    std::sort(slices.begin(), slices.end(), [](const SliceHeader& a, const SliceHeader& b) {
        return a.along != b.along ? a.along < b.along : a.file < b.file;
    });

    Series out;
    out.uid = chosen->uid;
    out.description = chosen->description;
    Geometry& g = out.geometry;
    g.size = {first.columns, first.rows, slices.size()};
    g.spacing = {first.spacing_column, first.spacing_row, first.thickness > 0 ? first.thickness : 1.0};
    for (int i = 0; i < 3; ++i) g.direction[i][0] = first.row[i], g.direction[i][1] = first.column[i], g.direction[i][2] = normal[i];
    g.origin = slices.front().position;
    out.slice_thickness = first.thickness;
    if (!first.pixel_type) throw InputError(folder, first.file + ": an unsupported pixel type");
    out.pixel_type = *first.pixel_type;
    if (slices.size() > 1) {
        const double mean_step = (slices.back().along - slices.front().along) / double(slices.size() - 1);
        double worst = 0.0;
        std::size_t worst_at = 0;
        for (std::size_t i = 0; i + 1 < slices.size(); ++i) {
            const double step = slices[i + 1].along - slices[i].along;
            if (step < 1e-3)
                throw InputError(folder, "two slices at the same position along the normal (" + slices[i].file + ", " +
                                             slices[i + 1].file + ")");
            if (std::abs(step - mean_step) > worst) worst = std::abs(step - mean_step), worst_at = i;
        }
        // Scanners write positions rounded to a few decimals, and some jitter (the MR series in tests/data by up
        // to 0.9 %); a missing slice doubles a step.
        if (worst > 0.1 * mean_step)
            throw InputError(folder, "non-uniform slice spacing: the step after " + slices[worst_at].file + " is " +
                                         short_text(slices[worst_at + 1].along - slices[worst_at].along) +
                                         " mm where the mean is " + short_text(mean_step) + " mm (a missing slice?)");
        g.spacing[2] = mean_step;
        // Within the limit the grid takes the mean step (dcm2niix takes the first gap): say by how much the
        // slices stray from it.
        if (worst > 0.01 * mean_step)
            out.warnings.push_back("slice spacing varies by up to " + short_text(100.0 * worst / mean_step) +
                                   " % of the mean " + short_text(mean_step) + " mm (the mean is used; slices are up to " +
                                   short_text(worst_offset(slices, mean_step)) + " mm from their grid positions)");
        // Gantry tilt: the stack does not advance along the normal (its slices are sheared).
        Vec3 drift{};
        for (int i = 0; i < 3; ++i) drift[i] = slices.back().position[i] - slices.front().position[i];
        const double along = dot3(drift, normal);
        Vec3 across{};
        for (int i = 0; i < 3; ++i) across[i] = drift[i] - along * normal[i];
        const double tilt = std::atan2(std::sqrt(dot3(across, across)), along) * 180.0 / pi;
        if (tilt > 0.1)
            throw InputError(folder, "gantry tilt: the slices advance " + short_text(tilt) +
                                         " degrees off their normal (fovea's grids are not sheared; dcm2niix corrects tilt)");
    }
    for (const SliceHeader& s : slices) out.files.push_back(s.file);
    return out;
}

void read_series(const std::string& folder, const Series& s, float* out) {
    using Image = itk::Image<float, 3>;
    LibraryChatter quiet;  // GDCM prints to std::cerr and std::cout
    auto reader = itk::ImageSeriesReader<Image>::New();
    auto io = itk::GDCMImageIO::New();
    reader->SetImageIO(io);
    reader->SetFileNames(s.files);
    try {
        reader->Update();
    } catch (const itk::ExceptionObject& e) {
        throw InputError(folder, "cannot read the series' pixel data: " + itk_reason(e));
    }
    const Image* image = reader->GetOutput();
    const auto size = image->GetLargestPossibleRegion().GetSize();
    for (int a = 0; a < 3; ++a)
        if (size[a] != s.geometry.size[a]) throw InputError(folder, "the pixel data do not match the headers' sizes");
    std::copy(image->GetBufferPointer(), image->GetBufferPointer() + s.geometry.voxel_count(), out);
}

}  // namespace fovea::io::dicom
