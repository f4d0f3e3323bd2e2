// SPDX-License-Identifier: GPL-3.0-or-later
// The ISA-L deflate codec (tools/volume_io/deflate_codec.hpp) against zlib, an independent implementation:
// what fovea writes in chunks on several threads is one ordinary gzip or zlib stream, the same bytes for any
// thread count; what it reads it checks.
#include <catch2/catch.hpp>

#include <zlib.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <unistd.h>
#include <vector>

#include "tools/volume_io/deflate_codec.hpp"
#include "tools/volume_io/payload_reader.hpp"

namespace fs = std::filesystem;
using namespace fovea::io;

namespace {

// A payload that compresses like a CT volume: smooth int16-like values with noise in the low bits (callers take
// a few 1 MiB chunks and not a whole number of them).
std::vector<unsigned char> payload(std::size_t bytes) {
    std::vector<unsigned char> out(bytes);
    std::uint32_t state = 12345;
    for (std::size_t i = 0; i < bytes; i += 2) {
        state = state * 1664525u + 1013904223u;
        const int value = int(1000.0 * std::sin(double(i) * 1e-4)) + int(state >> 28);
        out[i] = static_cast<unsigned char>(value & 0xff);
        if (i + 1 < bytes) out[i + 1] = static_cast<unsigned char>((value >> 8) & 0xff);
    }
    return out;
}

std::vector<unsigned char> compressed(const std::vector<unsigned char>& data, deflate::Wrapper wrapper, int level, int threads,
                                      deflate::CompressResult* result = nullptr) {
    std::vector<unsigned char> out;
    const deflate::CompressResult r = deflate::compress(
        data.size(), [&](std::size_t offset, std::size_t n, unsigned char* dest) { std::memcpy(dest, data.data() + offset, n); },
        [&](const unsigned char* d, std::size_t n) { out.insert(out.end(), d, d + n); }, wrapper, level, threads);
    if (r.index_offset > 0) std::memcpy(out.data() + r.index_offset, r.index.data(), r.index.size());
    if (result) *result = r;
    REQUIRE(r.bytes == out.size());
    return out;
}

// zlib's inflate with automatic gzip/zlib header detection; throws on any error, checksum included.
std::vector<unsigned char> zlib_inflate(const std::vector<unsigned char>& in, std::size_t expected) {
    std::vector<unsigned char> out(expected + 16);
    z_stream z{};
    REQUIRE(inflateInit2(&z, 15 + 32) == Z_OK);
    z.next_in = const_cast<unsigned char*>(in.data());
    z.avail_in = unsigned(in.size());
    z.next_out = out.data();
    z.avail_out = unsigned(out.size());
    const int status = inflate(&z, Z_FINISH);
    inflateEnd(&z);
    REQUIRE(status == Z_STREAM_END);
    CHECK(z.avail_in == 0);
    out.resize(z.total_out);
    return out;
}

fs::path scratch_file(const std::string& name, const std::vector<unsigned char>& bytes) {
    const fs::path dir = fs::temp_directory_path() / ("fovea-test-deflate-" + std::to_string(::getpid()));
    fs::create_directories(dir);
    const fs::path p = dir / name;
    std::FILE* f = std::fopen(p.c_str(), "wb");
    std::fwrite(bytes.data(), 1, bytes.size(), f);
    std::fclose(f);
    return p;
}

std::vector<unsigned char> inflater_read(const fs::path& p, deflate::Wrapper wrapper, std::size_t bytes) {
    std::FILE* f = std::fopen(p.c_str(), "rb");
    REQUIRE(f);
    std::vector<unsigned char> out(bytes);
    try {
        deflate::Inflater inflater(f, wrapper);
        inflater.read(out.data(), bytes);
        inflater.finish();
    } catch (...) {
        std::fclose(f);
        throw;
    }
    std::fclose(f);
    return out;
}

}  // namespace

TEST_CASE("chunked deflate is one stream zlib reads, at every level, and the same bytes on any thread count", "[deflate]") {
    const std::vector<unsigned char> data = payload((std::size_t(9) << 20) + 12345);
    const auto wrapper = GENERATE(deflate::Wrapper::gzip, deflate::Wrapper::zlib);
    const int level = GENERATE(0, 1, 2, 3);
    INFO("level " << level << (wrapper == deflate::Wrapper::gzip ? " gzip" : " zlib"));
    const std::vector<unsigned char> one = compressed(data, wrapper, level, 1);
    CHECK(zlib_inflate(one, data.size()) == data);
    const std::vector<unsigned char> three = compressed(data, wrapper, level, 3);
    const std::size_t differs = std::size_t(std::mismatch(one.begin(), one.end(), three.begin(), three.end()).first - one.begin());
    INFO("sizes " << one.size() << " and " << three.size() << ", first difference at byte " << differs);
    CHECK(differs == one.size());
    CHECK(three.size() == one.size());
    CHECK(one.size() <= deflate::compressed_bound(data.size(), wrapper));
    if (level > 0) CHECK(one.size() < data.size() * 9 / 10);
}

TEST_CASE("chunks are 1 MiB until the index would outgrow the gzip extra field, then whole MiB", "[deflate]") {
    constexpr std::size_t mib = std::size_t(1) << 20, fits = (65535 - 4 - 8) / 4;  // chunks the FEXTRA field holds
    CHECK(deflate::chunk_bytes_for(0) == mib);
    CHECK(deflate::chunk_bytes_for(fits * mib) == mib);
    CHECK(deflate::chunk_bytes_for(fits * mib + 1) == 2 * mib);
    for (std::size_t total : {fits * mib + 1, std::size_t(1) << 40, (std::size_t(1) << 40) + 3}) {
        const std::size_t chunk = deflate::chunk_bytes_for(total);
        CHECK(chunk % mib == 0);
        CHECK((total + chunk - 1) / chunk <= fits);
    }
    // The reader takes chunks up to 64 MiB: indexed (parallel) reads up to 1023 GiB, serial ones past that.
    CHECK(deflate::chunk_bytes_for(std::size_t(1023) << 30) <= std::size_t(64) << 20);
    CHECK(deflate::chunk_bytes_for(std::size_t(1) << 40) > std::size_t(64) << 20);
}

TEST_CASE("empty and one-byte payloads make valid streams", "[deflate]") {
    for (std::size_t n : {std::size_t(0), std::size_t(1)}) {
        const std::vector<unsigned char> data(n, 7);
        for (auto wrapper : {deflate::Wrapper::gzip, deflate::Wrapper::zlib})
            CHECK(zlib_inflate(compressed(data, wrapper, 1, 2), n) == data);
    }
}

TEST_CASE("the gzip chunk index says where every chunk starts, and each chunk inflates alone to its bytes", "[deflate]") {
    const std::vector<unsigned char> data = payload((std::size_t(2) << 20) + 12345);  // 1 MiB chunks
    deflate::CompressResult r;
    const std::vector<unsigned char> stream = compressed(data, deflate::Wrapper::gzip, 1, 2, &r);
    const fs::path p = scratch_file("indexed.gz", stream);
    std::FILE* f = std::fopen(p.c_str(), "rb");
    const auto index = deflate::read_chunk_index(f, stream.size());
    std::fclose(f);
    REQUIRE(index);
    REQUIRE(index->starts.size() == 4);  // 3 chunks
    CHECK(index->starts.back() + 8 == stream.size());
    std::uint32_t crc = 0;
    for (std::size_t i = 0; i + 1 < index->starts.size(); ++i) {
        const std::size_t begin = i * index->chunk_bytes, n = std::min(index->chunk_bytes, data.size() - begin);
        std::vector<unsigned char> out(n);
        const std::uint32_t part = deflate::inflate_chunk(stream.data() + index->starts[i], index->starts[i + 1] - index->starts[i],
                                                          out.data(), n, i + 2 == index->starts.size());
        CHECK(std::memcmp(out.data(), data.data() + begin, n) == 0);
        crc = i == 0 ? part : deflate::combine_crc(crc, part, n);
    }
    CHECK(crc == std::uint32_t(crc32(0, data.data(), unsigned(data.size()))));
    // A chunk given the wrong length is refused, not read past.
    std::vector<unsigned char> out(index->chunk_bytes);
    CHECK_THROWS_AS(deflate::inflate_chunk(stream.data() + index->starts[0], index->starts[1] - index->starts[0] - 1, out.data(),
                                           out.size(), false),
                    deflate::StreamError);
}

TEST_CASE("the inflater reads streams of other writers, concatenated gzip members, and refuses corrupt or short ones", "[deflate]") {
    const std::vector<unsigned char> data = payload(300000);
    // Two gzip members written by zlib itself, split at an odd byte.
    std::vector<unsigned char> members;
    for (auto [begin, end] : {std::pair<std::size_t, std::size_t>{0, 123457}, {123457, data.size()}}) {
        z_stream z{};
        REQUIRE(deflateInit2(&z, 6, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) == Z_OK);
        std::vector<unsigned char> out(deflateBound(&z, uLong(end - begin)));
        z.next_in = const_cast<unsigned char*>(data.data() + begin);
        z.avail_in = unsigned(end - begin);
        z.next_out = out.data();
        z.avail_out = unsigned(out.size());
        REQUIRE(::deflate(&z, Z_FINISH) == Z_STREAM_END);
        members.insert(members.end(), out.begin(), out.begin() + std::ptrdiff_t(z.total_out));
        deflateEnd(&z);
    }
    CHECK(inflater_read(scratch_file("members.gz", members), deflate::Wrapper::gzip, data.size()) == data);

    std::vector<unsigned char> one = compressed(data, deflate::Wrapper::gzip, 1, 1);
    CHECK(inflater_read(scratch_file("one.gz", one), deflate::Wrapper::gzip, data.size()) == data);
    std::vector<unsigned char> bad_crc = one;
    bad_crc[bad_crc.size() - 6] ^= 0x40;
    CHECK_THROWS_WITH(inflater_read(scratch_file("bad-crc.gz", bad_crc), deflate::Wrapper::gzip, data.size()),
                      Catch::Contains("checksum"));
    std::vector<unsigned char> short_stream(one.begin(), one.begin() + std::ptrdiff_t(one.size() / 2));
    CHECK_THROWS_WITH(inflater_read(scratch_file("short.gz", short_stream), deflate::Wrapper::gzip, data.size()),
                      Catch::Contains("truncated"));
    std::vector<unsigned char> zlib_stream = compressed(data, deflate::Wrapper::zlib, 2, 2);
    CHECK(inflater_read(scratch_file("one.zlib", zlib_stream), deflate::Wrapper::zlib, data.size()) == data);
    zlib_stream[zlib_stream.size() - 1] ^= 1;
    CHECK_THROWS_WITH(inflater_read(scratch_file("bad.zlib", zlib_stream), deflate::Wrapper::zlib, data.size()),
                      Catch::Contains("checksum"));
}

namespace {

// zlib's deflate with a full flush every `flush_every` bytes (as pigz-like writers do), or none (0).
std::vector<unsigned char> zlib_with_flushes(const std::vector<unsigned char>& data, std::size_t flush_every) {
    z_stream z{};
    REQUIRE(deflateInit(&z, 1) == Z_OK);
    std::vector<unsigned char> out(deflateBound(&z, uLong(data.size())) + 64 * (data.size() / 4096 + 1));
    z.next_out = out.data();
    z.avail_out = unsigned(out.size());
    std::size_t at = 0;
    while (at < data.size()) {
        const std::size_t n = flush_every ? std::min(flush_every, data.size() - at) : data.size() - at;
        z.next_in = const_cast<unsigned char*>(data.data() + at);
        z.avail_in = unsigned(n);
        at += n;
        const int flush = at == data.size() ? Z_FINISH : Z_FULL_FLUSH;
        REQUIRE(::deflate(&z, flush) == (flush == Z_FINISH ? Z_STREAM_END : Z_OK));
    }
    out.resize(z.total_out);
    deflateEnd(&z);
    return out;
}

// The samples of a zlib stream of float32 read through read_payload (MetaImage's path), on `threads` threads.
std::vector<float> read_zlib_floats(const fs::path& p, std::size_t count, int threads) {
    PayloadSource source;
    source.file = p.string();
    source.encoding = PayloadSource::Encoding::zlib;
    source.type = PixelType::float32;
    std::vector<float> out(count);
    read_payload(source, count, out.data(), threads);
    return out;
}

// Byte for byte (the payload's bytes taken as floats include NaN patterns, which == would call unequal).
bool same_bytes(const std::vector<float>& read, const std::vector<unsigned char>& data) {
    return read.size() * 4 <= data.size() && std::memcmp(read.data(), data.data(), read.size() * 4) == 0;
}

}  // namespace

TEST_CASE("a zlib stream fovea wrote is found to be in chunks and read a chunk per thread, others read whole", "[deflate]") {
    const std::vector<unsigned char> data = payload((std::size_t(3) << 20) + 4000);  // 4 chunks of 1 MiB
    const std::size_t count = data.size() / 4;
    const std::vector<unsigned char> ours = compressed(data, deflate::Wrapper::zlib, 1, 2);
    const fs::path p = scratch_file("ours.zlib", ours);
    {
        std::FILE* f = std::fopen(p.c_str(), "rb");
        const auto index = deflate::find_flush_index(fileno(f), 0, ours.size(), data.size(), 2);
        std::fclose(f);
        REQUIRE(index);
        CHECK(index->chunk_bytes == std::size_t(1) << 20);
        REQUIRE(index->starts.size() == 5);
        CHECK(index->starts.front() == 2);
        CHECK(index->starts.back() + 4 == ours.size());
    }
    CHECK(same_bytes(read_zlib_floats(p, count, 2), data));
    CHECK(same_bytes(read_zlib_floats(p, count, 1), data));

    // zlib's own stream has no markers: no index, read whole.
    const std::vector<unsigned char> plain = zlib_with_flushes(data, 0);
    const fs::path q = scratch_file("plain.zlib", plain);
    std::FILE* f = std::fopen(q.c_str(), "rb");
    CHECK_FALSE(deflate::find_flush_index(fileno(f), 0, plain.size(), data.size(), 2));
    std::fclose(f);
    CHECK(same_bytes(read_zlib_floats(q, count, 2), data));

    // Full flushes at other places, as many as fovea's would be: the guess fails its exact-length check, and the
    // stream is read whole, correctly.
    const std::vector<unsigned char> other = zlib_with_flushes(data, data.size() / 4 + 1);
    const fs::path r = scratch_file("other.zlib", other);
    f = std::fopen(r.c_str(), "rb");
    const auto guessed = deflate::find_flush_index(fileno(f), 0, other.size(), data.size(), 2);
    std::fclose(f);
    CHECK(guessed);  // 3 markers, as fovea's 4 chunks would have
    CHECK(same_bytes(read_zlib_floats(r, count, 2), data));

    // A damaged stream of ours is refused (by the whole-stream read that the failed guess falls back to).
    std::vector<unsigned char> damaged = ours;
    damaged[damaged.size() - 1] ^= 1;
    CHECK_THROWS_WITH(read_zlib_floats(scratch_file("damaged.zlib", damaged), count, 2), Catch::Contains("checksum"));
}
