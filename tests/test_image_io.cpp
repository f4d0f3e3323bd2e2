// SPDX-License-Identifier: GPL-3.0-or-later
// 2-D image outputs read back through OpenImageIO.
#include <catch2/catch.hpp>

#include <OpenImageIO/imageio.h>

#include <filesystem>
#include <unistd.h>

#include "tools/common/errors.hpp"
#include "tools/image_io/image_io.hpp"

namespace fs = std::filesystem;
using namespace fovea;

namespace {

fs::path scratch() {
    static const fs::path dir = [] {
        const fs::path d = fs::temp_directory_path() / ("fovea-test-image-" + std::to_string(::getpid()));
        fs::remove_all(d);
        fs::create_directories(d);
        return d;
    }();
    return dir;
}

// A 200x3 ramp 0..199 in x, repeated on every row.
Volume ramp() {
    Geometry g;
    g.size = {200, 3, 1};
    Volume v(g);
    for (std::size_t j = 0; j < 3; ++j)
        for (std::size_t i = 0; i < 200; ++i) v.at(i, j, 0) = float(i);
    return v;
}

template <class T>
std::vector<T> read_back(const std::string& path, OIIO::TypeDesc type, int& width, int& height) {
    auto in = OIIO::ImageInput::open(path);
    REQUIRE(in);
    const OIIO::ImageSpec& spec = in->spec();
    width = spec.width;
    height = spec.height;
    REQUIRE(spec.nchannels == 1);
    std::vector<T> pixels(std::size_t(width) * std::size_t(height));
    REQUIRE(in->read_image(0, 0, 0, 1, type, pixels.data()));
    return pixels;
}

}  // namespace

TEST_CASE("an explicit window maps LEVEL-WIDTH/2 to black and LEVEL+WIDTH/2 to white", "[image]") {
    const std::string path = (scratch() / "w.png").string();
    io::ImageOutputOptions options;
    options.window = {100.0, 100.0};  // 50 -> 0, 150 -> 255
    io::write_image(ramp(), path, options);
    int w = 0, h = 0;
    const auto px = read_back<std::uint8_t>(path, OIIO::TypeDesc::UINT8, w, h);
    CHECK(w == 200);
    CHECK(h == 3);
    CHECK(px[0] == 0);
    CHECK(px[50] == 0);
    CHECK(px[100] == 128);  // 127.5 rounds away from zero
    CHECK(px[150] == 255);
    CHECK(px[199] == 255);
    CHECK(px[200 + 100] == 128);
}

TEST_CASE("16-bit PNG and TIFF keep the finer steps, --invert flips", "[image]") {
    io::ImageOutputOptions options;
    options.window = {100.0, 200.0};  // 0 -> 0, 200 -> 65535
    options.bits = 16;
    for (const char* name : {"w16.png", "w16.tif"}) {
        const std::string path = (scratch() / name).string();
        io::write_image(ramp(), path, options);
        int w = 0, h = 0;
        const auto px = read_back<std::uint16_t>(path, OIIO::TypeDesc::UINT16, w, h);
        CHECK(px[1] == std::uint16_t(std::lround(65535.0 / 200.0)));
        CHECK(px[199] == std::uint16_t(std::lround(65535.0 * 199.0 / 200.0)));
    }
    options.invert = true;
    options.bits = 8;
    const std::string path = (scratch() / "inv.png").string();
    io::write_image(ramp(), path, options);
    int w = 0, h = 0;
    const auto px = read_back<std::uint8_t>(path, OIIO::TypeDesc::UINT8, w, h);
    CHECK(px[0] == 255);
    CHECK(px[199] == 1);  // 1 - 199/200 of 255 = 1.275
}

TEST_CASE("the automatic window spans the 0.5 to 99.5 percentiles, ignoring outliers", "[image]") {
    Volume v = ramp();
    v.at(0, 0, 0) = -1e6f;  // one outlier must not wash out the image
    v.at(1, 0, 0) = std::numeric_limits<float>::quiet_NaN();
    const io::DisplayWindow win = io::choose_window(v, {});
    CHECK(win.automatic);
    // 599 finite samples sorted: -1e6, 0, 0, 1, 1, 1, 2 x3, ..., 199 x3; ranks round(0.005 * 598) = 3
    // and round(0.995 * 598) = 595 hold 1 and 198.
    CHECK(win.low == Approx(1.0));
    CHECK(win.high == Approx(198.0));
}

TEST_CASE("EXR stores the windowed value as float", "[image]") {
    const std::string path = (scratch() / "w.exr").string();
    io::ImageOutputOptions options;
    options.window = {100.0, 200.0};
    io::write_image(ramp(), path, options);
    int w = 0, h = 0;
    const auto px = read_back<float>(path, OIIO::TypeDesc::FLOAT, w, h);
    CHECK(px[37] == Approx(37.0 / 200.0).epsilon(1e-6));
}

TEST_CASE("3-D results and unknown image formats are refused before writing", "[image]") {
    Geometry g;
    g.size = {4, 4, 2};
    CHECK_THROWS_WITH(io::write_image(Volume(g), (scratch() / "v.png").string(), {}), Catch::Contains("2 slices"));
    CHECK_THROWS_AS(io::write_image(ramp(), (scratch() / "v.bmp").string(), {}), UsageError);
    CHECK_FALSE(fs::exists(scratch() / "v.png"));
}
