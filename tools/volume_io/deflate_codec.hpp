// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// Deflate through ISA-L (docs/methods.md 2, compression): the compressed outputs of every tool and the compressed payloads
// fovea reads itself. Plain C++ over callbacks: no file formats here.
//
// Writing splits the payload into chunks that the threads compress independently, each but the last ending in a
// full flush, so their concatenation is one ordinary deflate stream (pigz does the same): one gzip member or one
// zlib stream, which gunzip, zlib, teem, nibabel and pynrrd read as any other. Chunks go out in order, so memory
// stays at a few chunks per thread however large the volume.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <optional>
#include <stdexcept>
#include <vector>

namespace fovea::io::deflate {

enum class Wrapper { gzip, zlib };

// ISA-L's levels. Level 1 is the default: measured on CT and resampled float volumes it is the fastest level whose
// files are within 10 % of zlib's default level (docs/methods.md 2, compression); level 0 is 19-24 % larger.
inline constexpr int min_level = 0, max_level = 3, default_level = 1;

// Fills dest with the payload bytes [offset, offset + bytes); called from several threads for disjoint ranges.
using Producer = std::function<void(std::size_t offset, std::size_t bytes, unsigned char* dest)>;
// Receives the compressed stream in order; throws to stop.
using Sink = std::function<void(const unsigned char* data, std::size_t bytes)>;

// gzip streams fovea writes carry an index of their chunks in the header's extra field (RFC 1952 2.3.1.1,
// subfield "FV": the chunk size, the chunk count, each chunk's compressed size; readers that do not know it skip
// it, as the RFC says), so that fovea inflates them on every thread too. The sizes are known only after the
// data: compress() leaves zeros there and says where they go, and the writer fills them in.
struct CompressResult {
    std::uint64_t bytes = 0;        // passed to the sink, wrapper included
    std::uint64_t index_offset = 0;  // where the chunk sizes go, from the stream's start (0: no index)
    std::vector<unsigned char> index;  // the bytes to write there
};

// Compresses `total` payload bytes.
CompressResult compress(std::size_t total, const Producer& produce, const Sink& sink, Wrapper wrapper, int level, int threads);

// A chunk index read from a gzip header: where each chunk's deflate data start (from the stream's start) and how
// many bytes each inflates to.
struct ChunkIndex {
    std::size_t chunk_bytes = 0;
    std::vector<std::uint64_t> starts;  // one more than the chunks: the last is where the trailer starts
};

// The index of the gzip stream at `in`'s current position, if it has one that is consistent with `stream_bytes`
// (the bytes from there to the end of the file). Leaves the position where it was.
std::optional<ChunkIndex> read_chunk_index(std::FILE* in, std::uint64_t stream_bytes);

// The chunks of a zlib stream fovea wrote (no header field to hold an index): every chunk but the last ends in
// a full flush's marker (00 00 ff ff), and all but the last inflate to chunk_bytes_for(total). The stream's
// deflate data (after the 2-byte header, before the 4-byte trailer) are scanned for the marker on `threads`
// threads; an index comes back only if exactly the expected number of markers is found. It is a guess that the
// reader confirms: each chunk must inflate to exactly its length and the adler32 must match the trailer. Reads
// with pread from `fd` at `stream_start` (the zlib header) for `stream_bytes`.
std::optional<ChunkIndex> find_flush_index(int fd, std::uint64_t stream_start, std::uint64_t stream_bytes, std::uint64_t total,
                                           int threads);

// Inflates one indexed chunk: exactly `in_bytes` of raw deflate data into exactly `out_bytes`; returns its crc32
// (gzip) or adler32 (zlib). Throws StreamError if the chunk is not that (a corrupt file or a wrong index).
std::uint32_t inflate_chunk(const unsigned char* in, std::size_t in_bytes, unsigned char* out, std::size_t out_bytes, bool last,
                            Wrapper check = Wrapper::gzip);

// crc32 of a whole from its parts: crc32_combine.
std::uint32_t combine_crc(std::uint32_t first, std::uint32_t second, std::uint64_t second_bytes);
// The same for the wrapper's check: crc32 (gzip) or adler32 (zlib).
std::uint32_t combine_check(Wrapper wrapper, std::uint32_t first, std::uint32_t second, std::uint64_t second_bytes);

// The size of compress()'s chunks for a payload of `total` bytes: 1 MiB, more (whole MiB) only where the chunk
// index would not fit a gzip header's extra field (over 16380 chunks).
std::size_t chunk_bytes_for(std::size_t total);

// An upper bound of compress()'s output size, for a header that must state it before the data (MetaImage).
std::uint64_t compressed_bound(std::size_t total, Wrapper wrapper);

// What is wrong with a compressed stream, worded for "FILE: <what>".
struct StreamError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

// Decompresses a gzip (one or more members) or zlib stream from `in`, starting at its current position, and
// hands out exactly the bytes asked for. Checksums are verified when a stream ends (finish()).
class Inflater {
public:
    Inflater(std::FILE* in, Wrapper wrapper);
    ~Inflater();
    Inflater(const Inflater&) = delete;
    Inflater& operator=(const Inflater&) = delete;

    // Fills dest with the next `bytes` decompressed bytes; throws StreamError if the stream ends first or is corrupt.
    void read(unsigned char* dest, std::size_t bytes);
    // Reads on to the end of the current stream (a little beyond the bytes needed, as the trailer follows them),
    // so that its checksum is checked; data after it are left alone.
    void finish();

private:
    bool refill();
    std::size_t step(unsigned char* dest, std::size_t bytes);
    struct State;
    State* state_;
};

}  // namespace fovea::io::deflate
