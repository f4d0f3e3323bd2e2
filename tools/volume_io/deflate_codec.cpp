// SPDX-License-Identifier: GPL-3.0-or-later
#include "tools/volume_io/deflate_codec.hpp"

#include <isa-l/crc.h>
#include <isa-l/igzip_lib.h>
#include <zlib.h>

#include <algorithm>
#include <cstring>
#include <memory>
#include <string>

#include <unistd.h>

#include "libresample/parallel_for.hpp"

namespace fovea::io::deflate {
namespace {

constexpr std::size_t max_indexed_chunks = (65535 - 4 - 8) / 4;


std::size_t chunk_out_capacity(std::size_t bytes) {
    // Incompressible input goes out as stored blocks: 5 bytes per 64 KiB block, plus a block header's worth.
    return bytes + bytes / 8192 + 5 * (bytes / 65535 + 2) + ISAL_DEF_MAX_HDR_SIZE + 64;
}

std::size_t level_buffer_bytes(int level) {
    switch (level) {
        case 1: return ISAL_DEF_LVL1_DEFAULT;
        case 2: return ISAL_DEF_LVL2_DEFAULT;
        case 3: return ISAL_DEF_LVL3_DEFAULT;
        default: return 0;
    }
}

struct Chunk {
    std::vector<unsigned char> raw, packed, level_buffer;
    std::size_t packed_bytes = 0;
    std::uint32_t check = 0;  // crc32 (gzip) or adler32 (zlib) of this chunk alone
    std::size_t raw_bytes = 0;
};

void compress_chunk(Chunk& c, bool last, int level, Wrapper wrapper) {
    // Zeroed first: isal_deflate_stateless_init leaves most of the state alone, and the stateless deflate reads
    // some of it (valgrind: its match search depended on stack garbage, so the bytes varied from run to run).
    isal_zstream s{};
    isal_deflate_stateless_init(&s);
    s.level = std::uint32_t(level);
    s.level_buf = c.level_buffer.empty() ? nullptr : c.level_buffer.data();
    s.level_buf_size = std::uint32_t(c.level_buffer.size());
    s.next_in = c.raw.data();
    s.avail_in = std::uint32_t(c.raw_bytes);
    s.next_out = c.packed.data();
    s.avail_out = std::uint32_t(c.packed.size());
    s.end_of_stream = last ? 1 : 0;
    // Every chunk but the last ends byte-aligned with no history carried over: the next one appends to it.
    s.flush = last ? NO_FLUSH : FULL_FLUSH;
    s.gzip_flag = IGZIP_DEFLATE;
    if (const int status = isal_deflate_stateless(&s); status != COMP_OK)
        throw std::runtime_error("ISA-L deflate failed (status " + std::to_string(status) + ")");
    c.packed_bytes = s.total_out;
    c.check = wrapper == Wrapper::gzip ? crc32_gzip_refl(0, c.raw.data(), c.raw_bytes)
                                       : isal_adler32(1, c.raw.data(), c.raw_bytes);
}

std::string inflate_problem(int status) {
    switch (status) {
        case ISAL_INCORRECT_CHECKSUM: return "corrupt compressed sample data (checksum mismatch)";
        case ISAL_INVALID_WRAPPER: case ISAL_UNSUPPORTED_METHOD: return "corrupt compressed sample data (not a gzip or zlib stream)";
        case ISAL_NEED_DICT: return "compressed sample data need a preset dictionary (not supported)";
        default: return "corrupt compressed sample data (invalid deflate stream)";
    }
}

void put_le32(unsigned char* p, std::uint32_t v) {
    for (int i = 0; i < 4; ++i) p[i] = static_cast<unsigned char>(v >> (8 * i));
}
void put_be32(unsigned char* p, std::uint32_t v) {
    for (int i = 0; i < 4; ++i) p[i] = static_cast<unsigned char>(v >> (8 * (3 - i)));
}

}  // namespace

// 1 MiB: a fresh history at each chunk costs 0.1 % of the size on CT, and each thread's buffers (a raw and a
// packed chunk) stay small beside the volume. Larger, in whole MiB, only where the index would not fit the
// gzip header's extra field (volumes over 16 GiB). A whole number of MiB keeps every sample in one chunk.
std::size_t chunk_bytes_for(std::size_t total) {
    constexpr std::size_t mib = std::size_t(1) << 20;
    const std::size_t mib_per_chunk = std::max<std::size_t>(1, (total + max_indexed_chunks * mib - 1) / (max_indexed_chunks * mib));
    return mib_per_chunk * mib;
}

std::uint64_t compressed_bound(std::size_t total, Wrapper) {
    const std::size_t chunk_bytes = chunk_bytes_for(total);
    const std::size_t chunks = std::max<std::size_t>(1, (total + chunk_bytes - 1) / chunk_bytes);
    return std::uint64_t(chunk_out_capacity(chunk_bytes)) * chunks + 18;
}

CompressResult compress(std::size_t total, const Producer& produce, const Sink& sink, Wrapper wrapper, int level, int threads) {
    if (level < min_level || level > max_level) throw std::invalid_argument("deflate level out of range");
    CompressResult result;
    std::uint64_t& written = result.bytes;
    auto emit = [&](const unsigned char* data, std::size_t bytes) {
        sink(data, bytes);
        written += bytes;
    };
    const std::size_t chunk_bytes = chunk_bytes_for(total);
    const std::size_t chunks = std::max<std::size_t>(1, (total + chunk_bytes - 1) / chunk_bytes);
    if (wrapper == Wrapper::gzip) {
        // No name, no time stamp (identical inputs give identical files), unknown OS per RFC 1952; FEXTRA holds
        // the chunk index (at most 16380 chunks).
        const bool indexed = chunks <= max_indexed_chunks;  // always, by chunk_bytes_for
        const unsigned char header[10] = {0x1f, 0x8b, 8, std::uint8_t(indexed ? 4 : 0), 0, 0, 0, 0, 0, 255};
        emit(header, sizeof header);
        if (indexed) {
            const std::size_t field = 8 + 4 * chunks;
            std::vector<unsigned char> subfield(4 + field, 0);
            subfield[0] = 'F', subfield[1] = 'V', subfield[2] = std::uint8_t(field & 0xff), subfield[3] = std::uint8_t(field >> 8);
            put_le32(subfield.data() + 4, std::uint32_t(chunk_bytes));
            put_le32(subfield.data() + 8, std::uint32_t(chunks));
            const unsigned char xlen[2] = {std::uint8_t(subfield.size() & 0xff), std::uint8_t(subfield.size() >> 8)};
            emit(xlen, 2);
            result.index_offset = written + 12;
            emit(subfield.data(), subfield.size());
            result.index.resize(4 * chunks);
        }
    } else {
        const unsigned char header[2] = {0x78, 0x01};  // 32 KiB window, "fastest" level hint; (0x7801 % 31) == 0
        emit(header, sizeof header);
    }
    const std::size_t workers = worker_count(chunks, threads);
    std::vector<Chunk> slots(workers);
    for (Chunk& c : slots) {
        c.raw.resize(std::min(chunk_bytes, total));
        c.packed.resize(chunk_out_capacity(c.raw.size()));
        c.level_buffer.resize(level_buffer_bytes(level));
    }
    std::uint32_t check = wrapper == Wrapper::gzip ? 0u : 1u;
    for (std::size_t first = 0; first < chunks; first += workers) {
        const std::size_t batch = std::min(workers, chunks - first);
        parallel_for(batch, int(batch), [&](std::size_t w) {
            Chunk& c = slots[w];
            const std::size_t index = first + w, begin = index * chunk_bytes;
            c.raw_bytes = std::min(chunk_bytes, total - begin);
            if (c.raw_bytes > 0) produce(begin, c.raw_bytes, c.raw.data());
            compress_chunk(c, index + 1 == chunks, level, wrapper);
        });
        for (std::size_t w = 0; w < batch; ++w) {
            const Chunk& c = slots[w];
            emit(c.packed.data(), c.packed_bytes);
            if (!result.index.empty()) put_le32(result.index.data() + 4 * (first + w), std::uint32_t(c.packed_bytes));
            check = wrapper == Wrapper::gzip ? std::uint32_t(crc32_combine(check, c.check, z_off_t(c.raw_bytes)))
                                             : std::uint32_t(adler32_combine(check, c.check, z_off_t(c.raw_bytes)));
        }
    }
    unsigned char trailer[8];
    if (wrapper == Wrapper::gzip) {
        put_le32(trailer, check);
        put_le32(trailer + 4, std::uint32_t(total));  // ISIZE is the length modulo 2^32 (RFC 1952)
        emit(trailer, 8);
    } else {
        put_be32(trailer, check);
        emit(trailer, 4);
    }
    return result;
}

std::uint32_t combine_crc(std::uint32_t first, std::uint32_t second, std::uint64_t second_bytes) {
    return std::uint32_t(crc32_combine(first, second, z_off_t(second_bytes)));
}

std::uint32_t combine_check(Wrapper wrapper, std::uint32_t first, std::uint32_t second, std::uint64_t second_bytes) {
    return wrapper == Wrapper::gzip ? combine_crc(first, second, second_bytes)
                                    : std::uint32_t(adler32_combine(first, second, z_off_t(second_bytes)));
}

std::optional<ChunkIndex> read_chunk_index(std::FILE* in, std::uint64_t stream_bytes) {
    const long start = std::ftell(in);
    if (start < 0) return std::nullopt;
    unsigned char fixed[12];
    const bool got = std::fread(fixed, 1, 12, in) == 12;
    auto restore = [&] { std::fseek(in, start, SEEK_SET); };
    // Only the header fovea writes: FEXTRA and nothing else, the "FV" subfield first.
    if (!got || fixed[0] != 0x1f || fixed[1] != 0x8b || fixed[2] != 8 || fixed[3] != 4) return restore(), std::nullopt;
    const std::size_t xlen = std::size_t(fixed[10]) | std::size_t(fixed[11]) << 8;
    std::vector<unsigned char> extra(xlen);
    if (xlen < 12 || std::fread(extra.data(), 1, xlen, in) != xlen || extra[0] != 'F' || extra[1] != 'V') return restore(), std::nullopt;
    restore();
    auto le32 = [&](std::size_t at) {
        return std::uint32_t(extra[at]) | std::uint32_t(extra[at + 1]) << 8 | std::uint32_t(extra[at + 2]) << 16 | std::uint32_t(extra[at + 3]) << 24;
    };
    const std::size_t field = std::size_t(extra[2]) | std::size_t(extra[3]) << 8;
    ChunkIndex index;
    index.chunk_bytes = le32(4);
    const std::size_t chunks = le32(8);
    // fovea writes 1 MiB chunks (more past 16 GiB); an index claiming chunks of more than 64 MiB is not fovea's (found by fuzzing: a
    // flipped bit asked for a 2 GiB chunk buffer).
    if (field + 4 != xlen || chunks == 0 || field != 8 + 4 * chunks || index.chunk_bytes == 0 || index.chunk_bytes > (std::size_t(64) << 20))
        return std::nullopt;
    std::uint64_t at = 12 + xlen;
    for (std::size_t i = 0; i < chunks; ++i) {
        index.starts.push_back(at);
        at += le32(12 + 4 * i);
    }
    index.starts.push_back(at);
    if (at + 8 > stream_bytes) return std::nullopt;
    return index;
}

std::optional<ChunkIndex> find_flush_index(int fd, std::uint64_t stream_start, std::uint64_t stream_bytes, std::uint64_t total,
                                           int threads) {
    static const unsigned char marker[4] = {0, 0, 0xff, 0xff};
    const std::size_t chunk = chunk_bytes_for(total);
    const std::uint64_t chunks = std::max<std::uint64_t>(1, (total + chunk - 1) / chunk);
    if (chunks < 2 || chunks > max_indexed_chunks || stream_bytes < 2 + 4 + 4 * (chunks - 1)) return std::nullopt;
    unsigned char header[2];
    if (pread(fd, header, 2, off_t(stream_start)) != 2 || (header[0] & 0x0f) != 8 || (header[1] & 0x20) != 0 ||
        ((unsigned(header[0]) << 8) | header[1]) % 31 != 0)
        return std::nullopt;  // not a zlib header, or one with a preset dictionary
    // Marker ends: where each chunk after the first starts. Each thread scans its share in blocks, the blocks
    // overlapping by 3 bytes so that no marker falls between two.
    const std::uint64_t first = 2, end = stream_bytes - 4, span = end - first;
    const std::size_t workers = worker_count(std::size_t(std::min<std::uint64_t>(span / (1 << 20) + 1, 64)), threads);
    std::vector<std::vector<std::uint64_t>> found(workers);
    parallel_for(workers, int(workers), [&](std::size_t w) {
        const std::uint64_t from = first + span * w / workers, to = first + span * (w + 1) / workers;
        constexpr std::size_t block = std::size_t(1) << 20;
        std::vector<unsigned char> buffer(block + 3);
        for (std::uint64_t at = from; at < to; at += block) {
            const std::size_t want = std::size_t(std::min<std::uint64_t>(block + 3, end - at));
            if (want < 4) break;
            if (pread(fd, buffer.data(), want, off_t(stream_start + at)) != ssize_t(want)) return;
            const std::size_t starts_here = std::size_t(std::min<std::uint64_t>(block, to - at));  // marker starts this block owns
            const unsigned char* p = buffer.data();
            const unsigned char* stop = buffer.data() + want;
            while ((p = static_cast<const unsigned char*>(memmem(p, std::size_t(stop - p), marker, 4))) != nullptr) {
                if (std::size_t(p - buffer.data()) >= starts_here) break;
                found[w].push_back(at + std::uint64_t(p - buffer.data()) + 4);
                if (found[w].size() > chunks) return;  // more markers than chunks: not fovea's layout
                p += 4;
            }
        }
    });
    ChunkIndex index;
    index.chunk_bytes = chunk;
    index.starts.push_back(first);
    for (const auto& f : found) index.starts.insert(index.starts.end(), f.begin(), f.end());
    if (index.starts.size() != chunks) return std::nullopt;
    index.starts.push_back(end);
    return index;
}

std::uint32_t inflate_chunk(const unsigned char* in, std::size_t in_bytes, unsigned char* out, std::size_t out_bytes, bool last,
                            Wrapper check) {
    inflate_state z;
    isal_inflate_init(&z);
    z.crc_flag = ISAL_DEFLATE;
    z.next_in = const_cast<unsigned char*>(in);
    z.avail_in = std::uint32_t(in_bytes);
    z.next_out = out;
    z.avail_out = std::uint32_t(out_bytes);
    const int status = isal_inflate(&z);
    if (status < 0) throw StreamError(inflate_problem(status));
    // A chunk fills its output exactly, uses all of its input, and only the last one ends the stream.
    // A chunk before the last ends at a block boundary, after a full flush's empty stored block (00 00 ff ff).
    static const unsigned char flush_marker[4] = {0, 0, 0xff, 0xff};
    const bool ended = last ? z.block_state == ISAL_BLOCK_FINISH
                            : z.block_state == ISAL_BLOCK_NEW_HDR && in_bytes >= 4 && std::memcmp(in + in_bytes - 4, flush_marker, 4) == 0;
    if (z.avail_out != 0 || z.avail_in != 0 || !ended)
        throw StreamError("corrupt compressed sample data (a chunk does not match the stream's index)");
    return check == Wrapper::gzip ? crc32_gzip_refl(0, out, out_bytes) : isal_adler32(1, out, out_bytes);
}

struct Inflater::State {
    std::FILE* in = nullptr;
    Wrapper wrapper;
    inflate_state z;
    std::vector<unsigned char> buffer = std::vector<unsigned char>(std::size_t(1) << 18);
    bool eof = false;
};

Inflater::Inflater(std::FILE* in, Wrapper wrapper) : state_(new State) {
    state_->in = in;
    state_->wrapper = wrapper;
    isal_inflate_init(&state_->z);
    state_->z.crc_flag = wrapper == Wrapper::gzip ? ISAL_GZIP : ISAL_ZLIB;
    state_->z.avail_in = 0;
}

Inflater::~Inflater() { delete state_; }

bool Inflater::refill() {
    State& s = *state_;
    if (s.eof) return false;
    const std::size_t got = std::fread(s.buffer.data(), 1, s.buffer.size(), s.in);
    if (got == 0) {
        s.eof = true;
        return false;
    }
    s.z.next_in = s.buffer.data();
    s.z.avail_in = std::uint32_t(got);
    return true;
}


// One isal_inflate step into [dest, dest + bytes); returns the bytes produced. At the end of the file ISA-L may
// still hold decoded output, so a step runs even with no input left; only a step that gives nothing then means
// the stream was cut short.
std::size_t Inflater::step(unsigned char* dest, std::size_t bytes) {
    State& s = *state_;
    if (s.z.avail_in == 0) refill();
    const std::uint32_t room = std::uint32_t(std::min<std::size_t>(bytes, std::size_t(1) << 30));
    s.z.next_out = dest;
    s.z.avail_out = room;
    const int status = isal_inflate(&s.z);
    if (status < 0) throw StreamError(inflate_problem(status));
    const std::size_t produced = room - s.z.avail_out;
    if (produced == 0 && s.z.block_state != ISAL_BLOCK_FINISH && s.z.avail_in == 0 && s.eof)
        throw StreamError("truncated compressed sample data (the stream ends early)");
    return produced;
}

void Inflater::read(unsigned char* dest, std::size_t bytes) {
    State& s = *state_;
    while (bytes > 0) {
        if (s.z.block_state == ISAL_BLOCK_FINISH) {
            // A further gzip member continues the data (gzip files may be concatenated); a zlib stream is one.
            if (s.wrapper != Wrapper::gzip || (s.z.avail_in == 0 && !refill()))
                throw StreamError("truncated compressed sample data (the stream ends early)");
            unsigned char* next = s.z.next_in;
            const std::uint32_t left = s.z.avail_in;
            isal_inflate_reset(&s.z);
            s.z.crc_flag = ISAL_GZIP;
            s.z.next_in = next;
            s.z.avail_in = left;
        }
        const std::size_t produced = step(dest, bytes);
        dest += produced;
        bytes -= produced;
    }
}

void Inflater::finish() {
    unsigned char scratch[4096];
    // The trailer holds the checksum; anything more than a little beyond the data is not read for it.
    for (int rounds = 0; state_->z.block_state != ISAL_BLOCK_FINISH && rounds < 256; ++rounds) step(scratch, sizeof scratch);
}

}  // namespace fovea::io::deflate
