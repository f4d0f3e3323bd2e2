// SPDX-License-Identifier: GPL-3.0-or-later
#include "tools/image_io/image_writer_plugin.hpp"

#include <OpenImageIO/imageio.h>

#include <string>

extern "C" const char* fovea_image_write(const char* path, int width, int height, int bits, const void* pixels) {
    static thread_local std::string error;
    auto out = OIIO::ImageOutput::create(path);
    if (!out) return (error = "OpenImageIO cannot write this format: " + OIIO::geterror()).c_str();
    const OIIO::TypeDesc type = bits == 32 ? OIIO::TypeDesc::FLOAT : bits == 16 ? OIIO::TypeDesc::UINT16 : OIIO::TypeDesc::UINT8;
    OIIO::ImageSpec spec{width, height, 1, type};
    spec.attribute("Software", "fovea");
    bool ok = out->open(path, spec);
    if (ok) ok = out->write_image(type, pixels);
    if (ok) ok = out->close();
    if (!ok) return (error = "image write failed: " + out->geterror()).c_str();
    return nullptr;
}
