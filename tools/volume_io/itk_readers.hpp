// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// What every ITK-backed reader of fovea turns ITK's answers into: an exception's innermost reason on one line,
// and a component type as fovea's PixelType. Include only where ITK is (volume_io.cpp, dicom_series.cpp).
#include <itkImageIOBase.h>

#include <optional>
#include <string>

#include "tools/volume_io/volume_io.hpp"

namespace fovea::io {

// ITK's descriptions span several lines and repeat the location, and teem's carry a whole call trace.
std::string itk_reason(const itk::ExceptionObject& e);

// Empty for the types fovea does not read (complex, vectors as components, ...).
std::optional<PixelType> pixel_type_of(itk::IOComponentEnum c);

}  // namespace fovea::io
