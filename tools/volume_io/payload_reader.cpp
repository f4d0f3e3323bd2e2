// SPDX-License-Identifier: GPL-3.0-or-later
#include "tools/volume_io/payload_reader.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <type_traits>
#include <vector>

#include <sys/stat.h>
#include <unistd.h>

#include "libresample/parallel_for.hpp"
#include "tools/common/files.hpp"
#include "tools/volume_io/deflate_codec.hpp"

namespace fovea::io {
namespace {

void swap_bytes(unsigned char* data, std::size_t count, std::size_t width) {
    for (std::size_t i = 0; i < count; ++i) std::reverse(data + i * width, data + (i + 1) * width);
}

// `in` is a chunk buffer from operator new (aligned for any sample type) or the volume's own float buffer.
template <class T>
void to_float(const unsigned char* in, std::size_t count, float* out, const std::optional<std::pair<double, double>>& scaling) {
    const T* typed = reinterpret_cast<const T*>(in);
    if (!scaling) {
        for (std::size_t i = 0; i < count; ++i) out[i] = float(typed[i]);  // vectorises
        return;
    }
    const double slope = scaling->first, intercept = scaling->second;
    for (std::size_t i = 0; i < count; ++i) out[i] = float(double(typed[i]) * slope + intercept);
}

void convert(PixelType type, const unsigned char* in, std::size_t count, float* out, const std::optional<std::pair<double, double>>& s) {
    switch (type) {
        case PixelType::uint8: return to_float<std::uint8_t>(in, count, out, s);
        case PixelType::int8: return to_float<std::int8_t>(in, count, out, s);
        case PixelType::uint16: return to_float<std::uint16_t>(in, count, out, s);
        case PixelType::int16: return to_float<std::int16_t>(in, count, out, s);
        case PixelType::uint32: return to_float<std::uint32_t>(in, count, out, s);
        case PixelType::int32: return to_float<std::int32_t>(in, count, out, s);
        case PixelType::uint64: return to_float<std::uint64_t>(in, count, out, s);
        case PixelType::int64: return to_float<std::int64_t>(in, count, out, s);
        case PixelType::float32: return to_float<float>(in, count, out, s);
        case PixelType::float64: return to_float<double>(in, count, out, s);
    }
}

std::uint32_t le32(const unsigned char* p) {
    return std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16 | std::uint32_t(p[3]) << 24;
}

std::uint32_t be32(const unsigned char* p) {
    return std::uint32_t(p[0]) << 24 | std::uint32_t(p[1]) << 16 | std::uint32_t(p[2]) << 8 | std::uint32_t(p[3]);
}

// The stream's chunks (from `index`) inflated a chunk per thread straight into the volume; `check` is the
// trailer's crc32 (gzip) or adler32 (zlib) of all `total` inflated bytes. Throws on corrupt data.
void read_chunks(std::FILE* file, const PayloadSource& source, std::size_t count, float* dest, int threads,
                 const deflate::ChunkIndex& index, deflate::Wrapper wrapper, std::uint32_t check) {
    const std::size_t width = pixel_type_bytes(source.type), chunk = index.chunk_bytes, chunks = index.starts.size() - 1;
    const std::uint64_t total = source.skip_inflated + std::uint64_t(count) * width;
    const bool as_is = source.type == PixelType::float32 && !source.big_endian && !source.scaling;
    const std::size_t workers = worker_count(chunks, threads);
    std::vector<std::vector<unsigned char>> packed(workers), inflated(workers);
    std::vector<std::uint32_t> checks(chunks);
    parallel_for_worker(chunks, threads, [&](std::size_t i, std::size_t w) {
        const std::uint64_t begin = std::uint64_t(i) * chunk, bytes = std::min<std::uint64_t>(chunk, total - begin);
        const std::uint64_t in_bytes = index.starts[i + 1] - index.starts[i];
        packed[w].resize(in_bytes);
        if (pread(fileno(file), packed[w].data(), in_bytes, off_t(source.offset + index.starts[i])) != ssize_t(in_bytes))
            throw std::runtime_error("truncated compressed sample data");
        // Whole chunks of float samples inflate into the volume itself; the rest goes through a chunk buffer.
        const bool direct = as_is && begin >= source.skip_inflated;
        if (!direct) inflated[w].resize(bytes);
        unsigned char* target = direct ? reinterpret_cast<unsigned char*>(dest) + (begin - source.skip_inflated) : inflated[w].data();
        checks[i] = deflate::inflate_chunk(packed[w].data(), in_bytes, target, bytes, i + 1 == chunks, wrapper);
        if (direct) return;
        const std::uint64_t from = std::max<std::uint64_t>(begin, source.skip_inflated);
        if (from >= begin + bytes) return;
        unsigned char* samples = target + (from - begin);
        const std::size_t n = std::size_t((begin + bytes - from) / width), first = std::size_t((from - source.skip_inflated) / width);
        if (source.big_endian && width > 1) swap_bytes(samples, n, width);
        convert(source.type, samples, n, dest + first, source.scaling);
    });
    std::uint32_t whole = checks[0];
    for (std::size_t i = 1; i < chunks; ++i)
        whole = deflate::combine_check(wrapper, whole, checks[i], std::min<std::uint64_t>(chunk, total - std::uint64_t(i) * chunk));
    if (whole != check) throw deflate::StreamError("corrupt compressed sample data (checksum mismatch)");
}

// Whether `index` can hold `total` inflated bytes: whole samples per chunk, the last chunk not empty.
bool index_fits(const deflate::ChunkIndex& index, const PayloadSource& source, std::uint64_t total) {
    const std::size_t width = pixel_type_bytes(source.type), chunk = index.chunk_bytes, chunks = index.starts.size() - 1;
    return source.skip_inflated % width == 0 && chunk % width == 0 && total <= std::uint64_t(chunk) * chunks &&
           total > std::uint64_t(chunk) * (chunks - 1);
}

// A gzip stream with fovea's chunk index (deflate_codec.hpp) or a zlib stream with fovea's full-flush chunks,
// inflated a chunk per thread. False when the stream is not laid out so (then it is read in one piece).
bool read_chunked(std::FILE* file, const PayloadSource& source, std::size_t count, float* dest, int threads) {
    struct stat st;
    if (fstat(fileno(file), &st) != 0 || std::uint64_t(st.st_size) < source.offset) return false;
    const std::uint64_t stream_bytes = std::uint64_t(st.st_size) - source.offset;
    const std::uint64_t total = source.skip_inflated + std::uint64_t(count) * pixel_type_bytes(source.type);
    if (source.encoding == PayloadSource::Encoding::gzip) {
        const std::optional<deflate::ChunkIndex> index = deflate::read_chunk_index(file, stream_bytes);
        if (!index || !index_fits(*index, source, total)) return false;
        unsigned char trailer[8];
        if (pread(fileno(file), trailer, 8, off_t(source.offset + index->starts.back())) != 8 || le32(trailer + 4) != std::uint32_t(total))
            return false;
        read_chunks(file, source, count, dest, threads, *index, deflate::Wrapper::gzip, le32(trailer));
        return true;
    }
    if (source.encoding != PayloadSource::Encoding::zlib || threads < 2) return false;
    const std::optional<deflate::ChunkIndex> index = deflate::find_flush_index(fileno(file), source.offset, stream_bytes, total, threads);
    if (!index || !index_fits(*index, source, total)) return false;
    unsigned char trailer[4];
    if (pread(fileno(file), trailer, 4, off_t(source.offset + index->starts.back())) != 4) return false;
    try {
        read_chunks(file, source, count, dest, threads, *index, deflate::Wrapper::zlib, be32(trailer));
    } catch (const deflate::StreamError&) {
        return false;  // the guess was wrong (another writer's flushes, or damage): the whole stream read in one piece decides
    }
    return true;
}

}  // namespace

void read_payload(const PayloadSource& source, std::size_t count, float* dest, int threads) {
    files::UniqueFile file(std::fopen(source.file.c_str(), "rb"));
    if (!file) throw std::runtime_error("cannot open the sample data: " + std::string(std::strerror(errno)));
    if (source.offset > 0 && std::fseek(file.get(), long(source.offset), SEEK_SET) != 0)
        throw std::runtime_error("cannot seek to the sample data");
    if (source.encoding != PayloadSource::Encoding::raw && read_chunked(file.get(), source, count, dest, threads)) return;
    std::unique_ptr<deflate::Inflater> inflater;
    if (source.encoding != PayloadSource::Encoding::raw)
        inflater = std::make_unique<deflate::Inflater>(
            file.get(), source.encoding == PayloadSource::Encoding::gzip ? deflate::Wrapper::gzip : deflate::Wrapper::zlib);
    std::size_t raw_total = 0;
    auto fill = [&](unsigned char* to, std::size_t bytes) {
        if (inflater) return inflater->read(to, bytes);
        const std::size_t got = std::fread(to, 1, bytes, file.get());
        raw_total += got;
        if (got != bytes) throw std::runtime_error("truncated or corrupt sample data");
    };
    if (source.skip_inflated > 0) {
        std::vector<unsigned char> skipped(source.skip_inflated);
        fill(skipped.data(), skipped.size());
    }
    const std::size_t width = pixel_type_bytes(source.type);
    const bool as_is = source.type == PixelType::float32 && !source.big_endian && !source.scaling;
    if (as_is) {
        fill(reinterpret_cast<unsigned char*>(dest), count * sizeof(float));
    } else {
        // A few MiB at a time in the file's type, converted into the volume.
        const std::size_t block = std::max<std::size_t>(1, (std::size_t(4) << 20) / width);
        std::vector<unsigned char> buffer(std::min(block, count) * width);
        for (std::size_t first = 0; first < count; first += block) {
            const std::size_t n = std::min(block, count - first);
            fill(buffer.data(), n * width);
            if (source.big_endian && width > 1) swap_bytes(buffer.data(), n, width);
            convert(source.type, buffer.data(), n, dest + first, source.scaling);
        }
    }
    if (inflater) inflater->finish();
}

}  // namespace fovea::io
