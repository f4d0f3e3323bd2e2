// SPDX-License-Identifier: GPL-3.0-or-later
#include "tools/volume_io/vector_volume_io.hpp"

#include <itkImageFileReader.h>
#include <itkMetaDataObject.h>
#include <itkVectorImage.h>

#include <algorithm>
#include <stdexcept>

#include "tools/common/errors.hpp"
#include "tools/common/files.hpp"
#include "tools/volume_io/volume_io.hpp"
#include "tools/volume_io/volume_writer.hpp"

namespace fovea::io {
namespace {

using VectorImage = itk::VectorImage<float, 3>;
constexpr unsigned components = 3;

std::string first_line(const itk::ExceptionObject& e) {
    std::string text = e.GetDescription();
    std::replace(text.begin(), text.end(), '\n', ' ');
    return text;
}

}  // namespace

void write_vector_volume(const VectorVolume& v, const std::string& path, const WriteOptions& options, const Metadata& extra) {
    // fovea reads scalar NIfTI only, so it does not write vector NIfTI either.
    if (!is_volume_path(path) || nifti_path(path))
        throw UsageError(path + ": unsupported volume format '" + files::extension_of(path) + "' for a vector volume (use .nrrd, .nhdr, .mha or .mhd)");
    if (v.components.size() != components * v.geometry.voxel_count())
        throw std::logic_error("write_vector_volume: component count does not match the geometry");
    const Metadata metadata = output_metadata(v.metadata, extra);
    files::PendingOutput pending(path, ".nrrd");
    WriteOptions float_options = options;
    float_options.type = PixelType::float32;
    write_vector_volume_file(v.components.data(), int(components), v.geometry, metadata, pending.write_path(), path, float_options);
    pending.commit();
}

VectorVolume read_vector_volume(const std::string& path) {
    if (files::is_stdio(path)) throw InputError(path, "vector volumes are read from files only, not stdin");
    // fovea's header checks first (they refuse what ITK's readers would crash on), then ITK reads the samples.
    const VolumeFileInfo info = read_volume_info(path, true);
    if (info.components != int(components)) throw InputError(path, "holds scalars, not 3-component vectors");
    auto reader = itk::ImageFileReader<VectorImage>::New();
    reader->SetFileName(path);
    try {
        reader->Update();
    } catch (const itk::ExceptionObject& e) {
        throw InputError(path, "cannot read: " + first_line(e));
    }
    VectorImage::Pointer image = reader->GetOutput();
    if (image->GetNumberOfComponentsPerPixel() != components)
        throw InputError(path, "expected 3 components per voxel, found " + std::to_string(image->GetNumberOfComponentsPerPixel()));
    VectorVolume v;
    const auto size = image->GetLargestPossibleRegion().GetSize();
    for (unsigned a = 0; a < 3; ++a) {
        v.geometry.size[a] = size[a];
        v.geometry.spacing[a] = image->GetSpacing()[a];
        v.geometry.origin[a] = image->GetOrigin()[a];
        for (unsigned c = 0; c < 3; ++c) v.geometry.direction[a][c] = image->GetDirection()[a][c];
    }
    const float* buffer = image->GetBufferPointer();
    v.components.assign(buffer, buffer + components * v.geometry.voxel_count());
    const auto& dict = image->GetMetaDataDictionary();
    for (const auto& key : dict.GetKeys()) {
        std::string value;
        if (itk::ExposeMetaData<std::string>(dict, key, value)) v.metadata[key] = value;
    }
    return v;
}

}  // namespace fovea::io
