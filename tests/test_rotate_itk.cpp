// SPDX-License-Identifier: GPL-3.0-or-later
// rotate-scaled against ITK (issue 7): the same transform file applied by
// ITK's ResampleImageFilter + LinearInterpolateImageFunction and by
// --method linear agrees to 1e-4 relative; transform files of every listed
// type read to the right affine map; real oblique anisotropic volumes survive
// identity and rigid round trips.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>

#include <itkAffineTransform.h>
#include <itkCompositeTransform.h>
#include <itkEuler3DTransform.h>
#include <itkImage.h>
#include <itkLinearInterpolateImageFunction.h>
#include <itkResampleImageFilter.h>
#include <itkScaleVersor3DTransform.h>
#include <itkSimilarity3DTransform.h>
#include <itkTransformFactoryBase.h>
#include <itkTransformFileReader.h>
#include <itkTransformFileWriter.h>
#include <itkTranslationTransform.h>
#include <itkVersorRigid3DTransform.h>

#include "libresample/affine_resample.hpp"
#include "tests/test_data.hpp"
#include "tools/rotate_scaled_step.hpp"
#include "tools/volume_io/transform_io.hpp"
#include "tools/volume_io/volume_io.hpp"

using namespace fovea;
namespace fs = std::filesystem;

namespace {

using Image = itk::Image<float, 3>;
using TransformBase = itk::Transform<double, 3, 3>;

fs::path work_folder() {
    const fs::path p = fs::temp_directory_path() / ("fovea-rotate-itk-" + std::to_string(::getpid()));
    fs::create_directories(p);
    return p;
}

Image::Pointer to_itk(const Volume& v) {
    auto image = Image::New();
    Image::RegionType region;
    Image::SizeType size;
    Image::SpacingType spacing;
    Image::PointType origin;
    Image::DirectionType direction;
    for (unsigned a = 0; a < 3; ++a) {
        size[a] = v.geometry.size[a];
        spacing[a] = v.geometry.spacing[a];
        origin[a] = v.geometry.origin[a];
        for (unsigned b = 0; b < 3; ++b) direction(a, b) = v.geometry.direction[a][b];
    }
    region.SetSize(size);
    image->SetRegions(region);
    image->SetSpacing(spacing);
    image->SetOrigin(origin);
    image->SetDirection(direction);
    image->Allocate();
    std::copy(v.samples.begin(), v.samples.end(), image->GetBufferPointer());
    return image;
}

TransformBase::Pointer itk_read(const std::string& path) {
    itk::TransformFactoryBase::RegisterDefaultTransforms();
    auto reader = itk::TransformFileReaderTemplate<double>::New();
    reader->SetFileName(path);
    reader->Update();
    return dynamic_cast<TransformBase*>(reader->GetTransformList()->front().GetPointer());
}

void itk_write(const itk::TransformBaseTemplate<double>* t, const std::string& path) {
    auto writer = itk::TransformFileWriterTemplate<double>::New();
    writer->SetInput(t);
    writer->SetFileName(path);
    writer->Update();
}

Volume itk_resample_linear(const Volume& in, const Geometry& out, const TransformBase* t, float fill) {
    using Filter = itk::ResampleImageFilter<Image, Image, double>;
    auto filter = Filter::New();
    filter->SetInput(to_itk(in));
    filter->SetTransform(t);
    filter->SetInterpolator(itk::LinearInterpolateImageFunction<Image, double>::New());
    Image::SizeType size;
    Image::SpacingType spacing;
    Image::PointType origin;
    Image::DirectionType direction;
    for (unsigned a = 0; a < 3; ++a) {
        size[a] = out.size[a];
        spacing[a] = out.spacing[a];
        origin[a] = out.origin[a];
        for (unsigned b = 0; b < 3; ++b) direction(a, b) = out.direction[a][b];
    }
    filter->SetSize(size);
    filter->SetOutputSpacing(spacing);
    filter->SetOutputOrigin(origin);
    filter->SetOutputDirection(direction);
    filter->SetDefaultPixelValue(fill);
    filter->SetNumberOfWorkUnits(2);
    filter->Update();
    Volume v(out);
    std::copy(filter->GetOutput()->GetBufferPointer(), filter->GetOutput()->GetBufferPointer() + v.samples.size(), v.samples.begin());
    return v;
}

double max_abs(const Volume& v) {
    double m = 0.0;
    for (float s : v.samples) m = std::max(m, double(std::abs(s)));
    return m;
}

// Named transforms of every type issue 7 lists, about the volume's centre.
std::vector<std::pair<std::string, itk::TransformBaseTemplate<double>::Pointer>> listed_transforms(const Vec3& c) {
    std::vector<std::pair<std::string, itk::TransformBaseTemplate<double>::Pointer>> list;
    itk::Point<double, 3> centre;
    for (unsigned a = 0; a < 3; ++a) centre[a] = c[a];
    itk::Vector<double, 3> translation;
    translation[0] = 3.5, translation[1] = -2.25, translation[2] = 4.0;
    itk::Vector<double, 3> axis;
    axis[0] = 1.0, axis[1] = 2.0, axis[2] = 3.0;

    auto euler = itk::Euler3DTransform<double>::New();
    euler->SetComputeZYX(true);
    euler->SetCenter(centre);
    euler->SetRotation(0.2, -0.35, 0.5);
    euler->SetTranslation(translation);
    list.emplace_back("Euler3D", euler.GetPointer());

    auto versor = itk::VersorRigid3DTransform<double>::New();
    versor->SetCenter(centre);
    versor->SetRotation(axis, 0.6);
    versor->SetTranslation(translation);
    list.emplace_back("VersorRigid3D", versor.GetPointer());

    auto similarity = itk::Similarity3DTransform<double>::New();
    similarity->SetCenter(centre);
    similarity->SetRotation(axis, -0.4);
    similarity->SetScale(1.2);
    list.emplace_back("Similarity3D", similarity.GetPointer());

    auto scale_versor = itk::ScaleVersor3DTransform<double>::New();
    scale_versor->SetCenter(centre);
    scale_versor->SetRotation(axis, 0.3);
    itk::Vector<double, 3> scales;
    scales[0] = 1.1, scales[1] = 0.9, scales[2] = 1.25;
    scale_versor->SetScale(scales);
    list.emplace_back("ScaleVersor3D", scale_versor.GetPointer());

    auto affine = itk::AffineTransform<double, 3>::New();
    affine->SetCenter(centre);
    itk::AffineTransform<double, 3>::MatrixType m;
    const double entries[3][3] = {{0.9, 0.2, -0.1}, {-0.15, 1.1, 0.25}, {0.05, -0.2, 0.95}};
    for (unsigned i = 0; i < 3; ++i)
        for (unsigned j = 0; j < 3; ++j) m(i, j) = entries[i][j];
    affine->SetMatrix(m);
    affine->SetTranslation(translation);
    list.emplace_back("Affine", affine.GetPointer());

    auto shift = itk::TranslationTransform<double, 3>::New();
    shift->SetOffset(translation);
    list.emplace_back("Translation", shift.GetPointer());

    auto composite = itk::CompositeTransform<double, 3>::New();
    composite->AddTransform(euler);
    composite->AddTransform(affine);
    list.emplace_back("Composite(Euler3D, Affine)", composite.GetPointer());
    return list;
}

// A smooth synthetic volume on an oblique anisotropic grid (values 0..~1000).
Volume synthetic(const Geometry& g) {
    Volume v(g);
    for (std::size_t k = 0; k < g.size[2]; ++k)
        for (std::size_t j = 0; j < g.size[1]; ++j)
            for (std::size_t i = 0; i < g.size[0]; ++i) {
                const Vec3 p = g.index_to_physical({double(i), double(j), double(k)}) - g.centre();
                v.at(i, j, k) = float(500.0 + 300.0 * std::cos(0.11 * p[0] + 0.05 * p[1]) * std::sin(0.07 * p[2] + 0.3) +
                                      100.0 * std::cos(0.02 * dot(p, p) / 10.0));
            }
    return v;
}

Geometry oblique_grid() {
    Geometry g;
    g.size = {40, 36, 22};
    g.spacing = {1.1, 0.9, 2.5};
    g.origin = {-20.0, 13.0, 5.0};
    g.direction = axis_angle_rotation({0.3, 1.0, -0.4}, 27.0);
    return g;
}

struct Comparison {
    double max_relative = 0.0;
    std::size_t fill_mismatches = 0;
};

// |fovea - itk| relative to max |input|. At the inside/outside boundary ([-0.5, n - 0.5)) a sample may
// be classified differently by 1 ulp of its continuous index; those are counted apart.
Comparison compare(const Volume& ours, const Volume& theirs, double scale, float fill) {
    Comparison c;
    for (std::size_t i = 0; i < ours.samples.size(); ++i) {
        const float a = ours.samples[i], b = theirs.samples[i];
        if ((a == fill) != (b == fill)) {
            ++c.fill_mismatches;
            continue;
        }
        c.max_relative = std::max(c.max_relative, std::abs(double(a) - double(b)) / scale);
    }
    return c;
}

}  // namespace

TEST_CASE("transform files of every listed type read to ITK's own point mapping", "[rotate][itk]") {
    const fs::path work = work_folder();
    for (const auto& [name, t] : listed_transforms({1.0, -2.0, 3.0})) {
        INFO(name);
        const std::string path = (work / "t.tfm").string();
        itk_write(t, path);
        const io::LoadedTransform loaded = io::read_affine_transform(path);
        // ITK reading the same file is the reference: ITK 5.2's in-memory ScaleVersor3DTransform keeps a stale
        // offset after SetScale (off by (S - 1) centre) until its parameters are set again, as reading does.
        const TransformBase::Pointer itk_t = itk_read(path);
        for (const Vec3 p : {Vec3{0, 0, 0}, Vec3{10, -20, 30}, Vec3{-55.5, 12.25, 7.0}}) {
            const auto q = itk_t->TransformPoint(TransformBase::InputPointType(p.data()));
            const Vec3 ours = loaded.transform.apply(p);
            // .tfm stores parameters as %.17g text: round trip exact to ~1e-15 relative.
            for (int a = 0; a < 3; ++a) CHECK(ours[a] == Approx(q[a]).margin(1e-9));
        }
    }
    fs::remove_all(work);
}

TEST_CASE("linear resampling (rotate-scaled --method linear) agrees with ITK's ResampleImageFilter + linear interpolation to 1e-4 relative", "[rotate][itk]") {
    fft::PlanCache plans(1, fft::Rigor::estimate);
    const fs::path work = work_folder();
    const Volume input = synthetic(oblique_grid());
    const float fill = -7.0f;
    for (const auto& [name, t] : listed_transforms(input.geometry.centre())) {
        INFO(name);
        const std::string path = (work / "t.tfm").string();
        itk_write(t, path);
        const AffineTransform ours = io::read_affine_transform(path).transform;
        const TransformBase::Pointer theirs = itk_read(path);
        // Output grid: the bounding box, and an isotropic axis-aligned grid (a registration's fixed image).
        Geometry fixed;
        fixed.size = {45, 40, 38};
        fixed.spacing = {1.0, 1.0, 1.0};
        fixed.origin = input.geometry.centre() - Vec3{22.0, 19.5, 18.5};
        for (const Geometry& grid : {bounding_grid(input.geometry, ours, input.geometry.spacing), fixed}) {
            const Volume a = resample_affine(input, grid, ours, AffineResampleOptions{AffineMethod::linear, fill, false, {}}, plans, 2);
            const Volume b = itk_resample_linear(input, grid, theirs, fill);
            const Comparison c = compare(a, b, max_abs(input), fill);
            // Both evaluate the same trilinear interpolant of the same samples in double and round to float:
            // differences come from float rounding (6e-8 relative) and from continuous indices that differ in the
            // last bits (1e-12 samples x a gradient below the value range per sample): far below 1e-4.
            WARN(name << " on " << grid.size[0] << "x" << grid.size[1] << "x" << grid.size[2] << ": max |fovea - ITK| / max |input| "
                      << c.max_relative << ", fill/inside disagreements " << c.fill_mismatches);
            CHECK(c.max_relative < 1e-4);
            CHECK(c.fill_mismatches <= grid.voxel_count() / 10000);
            std::size_t inside = 0;
            for (float s : b.samples) inside += s != fill;
            CHECK(inside > grid.voxel_count() / 5);  // the comparison covers real content
        }
    }
    fs::remove_all(work);
}

TEST_CASE("transform files that cannot be used are refused with the file's name", "[rotate][itk]") {
    const fs::path work = work_folder();
    const std::string garbage = (work / "garbage.tfm").string();
    std::ofstream(garbage) << "this is not a transform\n";
    CHECK_THROWS_WITH(io::read_affine_transform(garbage), Catch::StartsWith(garbage + ": not a readable ITK transform file"));
    CHECK_THROWS_WITH(io::read_affine_transform((work / "missing.tfm").string()), Catch::Contains("missing.tfm: no such file"));
    fs::remove_all(work);
}

namespace {

// RMS over the interior (at least `margin` samples from every face) of a - b, and of the data's
// neighbour differences along x (the error of misplacing every sample by one voxel, for scale).
struct InteriorErrors {
    double rms = 0.0, neighbour_rms = 0.0;
};

InteriorErrors interior_errors(const Volume& a, const Volume& b, std::size_t margin) {
    const Index3 n = a.size();
    double sum = 0.0, neighbour = 0.0;
    std::size_t count = 0;
    for (std::size_t k = margin; k + margin < n[2]; ++k)
        for (std::size_t j = margin; j + margin < n[1]; ++j)
            for (std::size_t i = margin; i + margin < n[0]; ++i) {
                const double d = double(a.at(i, j, k)) - double(b.at(i, j, k));
                const double g = double(b.at(i + 1, j, k)) - double(b.at(i, j, k));
                sum += d * d, neighbour += g * g;
                ++count;
            }
    return {std::sqrt(sum / double(count)), std::sqrt(neighbour / double(count))};
}

}  // namespace

TEST_CASE("oblique anisotropic MR volumes: identity reproduces them, a rigid round trip returns them", "[rotate][realdata]") {
    fft::PlanCache plans(1, fft::Rigor::estimate);
    for (const char* file : {"mr_epi_oblique_aniso_vox.nrrd", "mr_brain_pd_oblique_series.nrrd"}) {
        const std::string path = test_data(file);
        INFO(file);
        const Volume input = io::read_volume(path).volume;
        const double peak = max_abs(input);
        for (AffineMethod m : {AffineMethod::freq, AffineMethod::bspline3, AffineMethod::cubic, AffineMethod::linear,
                               AffineMethod::nearest}) {
            INFO(affine_method_name(m));
            const AffineTransform identity{};
            const Volume same = resample_affine(input, bounding_grid(input.geometry, identity, input.geometry.spacing),
                                                identity, AffineResampleOptions{m, 0.0f, false, {}}, plans, 2);
            REQUIRE(same.geometry.size == input.geometry.size);
            for (int a = 0; a < 3; ++a) CHECK(same.geometry.origin[a] == Approx(input.geometry.origin[a]).margin(1e-9));
            double worst = 0.0;
            for (std::size_t i = 0; i < input.samples.size(); ++i)
                worst = std::max(worst, double(std::abs(same.samples[i] - input.samples[i])));
            // Identity: an index copy for freq (no passes); every interpolating kernel is evaluated at integer
            // positions up to the rounding of (D S)^-1 D S for an oblique direction (1e-15 samples, so 1e-12 of the
            // peak); bspline3 runs its prefilter and evaluation in float/double, ~1e-6 of the peak.
            if (m == AffineMethod::freq) CHECK(same.samples == input.samples);
            CHECK(worst <= (m == AffineMethod::bspline3 ? 1e-5 : 1e-9) * peak);
        }
    }
}

TEST_CASE("oblique anisotropic MR volumes: a rigid transform and its inverse return them within the method's error", "[rotate][realdata]") {
    fft::PlanCache plans(1, fft::Rigor::estimate);
    for (const char* file : {"mr_epi_oblique_aniso_vox.nrrd", "mr_brain_pd_oblique_series.nrrd"}) {
        const std::string path = test_data(file);
        const Volume input = io::read_volume(path).volume;
        // About the slice normal (the third axis direction): a rotation within the slices, plus a shift, so
        // the thick slices are not interpolated across.
        const Vec3 normal = column(input.geometry.direction, 2);
        const AffineTransform rigid = centred_transform(axis_angle_rotation(normal, 17.0), input.geometry.centre(), {1.3, -0.7, 0.0});
        double previous = 0.0;
        for (AffineMethod m : {AffineMethod::freq, AffineMethod::bspline3, AffineMethod::cubic, AffineMethod::linear}) {
            const Volume moved = resample_affine(input, bounding_grid(input.geometry, rigid, input.geometry.spacing), rigid,
                                                 AffineResampleOptions{m, 0.0f, false, {}}, plans, 2);
            const Volume back = resample_affine(moved, input.geometry, inverse(rigid), AffineResampleOptions{m, 0.0f, false, {}}, plans, 2);
            const InteriorErrors e = interior_errors(back, input, 4);
            WARN(file << " " << affine_method_name(m) << ": round-trip RMS " << e.rms << " (neighbour differences RMS "
                      << e.neighbour_rms << ")");
            // The method's error: every interpolator here is exact for constants and linear ramps, so its
            // round-trip error is a fraction of the data's variation between neighbours; the sharper the
            // kernel the smaller the fraction (freq < bspline3 < cubic < linear: the order of their passbands).
            CHECK(e.rms < 0.5 * e.neighbour_rms);
            CHECK(e.rms > previous);
            previous = e.rms;
        }
    }
}

TEST_CASE("the rotate-scaled step with --transform FILE --method linear matches ITK on the same file", "[rotate][itk]") {
    const fs::path work = work_folder();
    const Volume input = synthetic(oblique_grid());
    ToolContext ctx(rotate_scaled_info, 2, true, "estimate");
    RotateScaledOptions opt;
    opt.input = "synthetic";
    opt.method = "linear";
    opt.fill = 3.0;
    opt.transform = (work / "composite.tfm").string();
    const auto transforms = listed_transforms(input.geometry.centre());
    itk_write(transforms.back().second, opt.transform);  // the composite
    const Volume ours = rotate_scaled(ctx, opt, input);
    const Volume theirs = itk_resample_linear(input, ours.geometry, itk_read(opt.transform), 3.0f);
    const Comparison c = compare(ours, theirs, max_abs(input), 3.0f);
    CHECK(c.max_relative < 1e-4);  // as above
    CHECK(c.fill_mismatches <= ours.geometry.voxel_count() / 10000);
    CHECK(ctx.report_extra()["transform_file"]["type"] == "CompositeTransform(Euler3DTransform, AffineTransform)");
    // --invert applies the inverse: composing both maps a point back onto itself.
    opt.invert = true;
    const AffineTransform inverted = rotate_scaled_transform(opt, input.geometry, nullptr);
    opt.invert = false;
    const AffineTransform forward = rotate_scaled_transform(opt, input.geometry, nullptr);
    const Vec3 p{12.0, -3.0, 40.0};
    const Vec3 back = inverted.apply(forward.apply(p));
    for (int a = 0; a < 3; ++a) CHECK(back[a] == Approx(p[a]).margin(1e-9));
    fs::remove_all(work);
}

TEST_CASE("motion options move the object: --rotate 0,0,90 takes +x to +y, --scale 2 doubles distances", "[rotate]") {
    Geometry g = oblique_grid();
    const Vec3 c = g.centre();
    RotateScaledOptions opt;
    opt.rotate = {0.0, 0.0, 90.0};
    opt.scale = {2.0};
    opt.translate = {1.0, 2.0, 3.0};
    // Resampling reads the input at T(y): the output point c + (0, 2 d, 0) + t shows the input point c + (d, 0, 0).
    const AffineTransform t = rotate_scaled_transform(opt, g, nullptr);
    const Vec3 shown = t.apply(c + Vec3{0.0, 10.0, 0.0} + Vec3{1.0, 2.0, 3.0});
    const Vec3 expected = c + Vec3{5.0, 0.0, 0.0};
    for (int a = 0; a < 3; ++a) CHECK(shown[a] == Approx(expected[a]).margin(1e-9));
    // --axis 0,0,1 --angle 90 is the same rotation; --center moves the fixed point.
    RotateScaledOptions about_axis;
    about_axis.axis = {0.0, 0.0, 1.0};
    about_axis.angle = 90.0;
    about_axis.center = {0.0, 0.0, 0.0};
    const AffineTransform t2 = rotate_scaled_transform(about_axis, g, nullptr);
    const Vec3 origin_shown = t2.apply({0.0, 0.0, 0.0});
    for (int a = 0; a < 3; ++a) CHECK(std::abs(origin_shown[a]) < 1e-12);
    const Vec3 y_shown = t2.apply({0.0, 1.0, 0.0});
    CHECK(y_shown[0] == Approx(1.0).margin(1e-12));
    CHECK(std::abs(y_shown[1]) < 1e-12);
}
