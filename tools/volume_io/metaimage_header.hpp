// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// fovea's own strict reader of MetaImage (.mha/.mhd) headers, run before ITK's
// MetaIO sees a file. MetaIO trusts its input: it sizes array reads and copies
// into fixed 10-element members by whatever NDims it parsed, copies string
// values into 255-byte buffers, and accepts ':' as well as '=' between key and
// value, so a header that slips past a looser check can overwrite its heap
// (found by fuzzing; see parse_header). This parser accepts the keys MetaIO
// reads for images only with well-formed values, any other "Key = text" line
// as metadata, and refuses everything else with one line saying why.
// Plain C++: no ITK here.
#include <cstdint>
#include <istream>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace fovea::io::metaimage {

// What the rest of the reader needs from a header that passed every check.
struct Header {
    int ndims = 0;
    std::vector<std::int64_t> dim_size;  // NDims entries, each >= 0
    std::string element_type;            // MET_UCHAR ... MET_DOUBLE
    int channels = 1;                    // ElementNumberOfChannels
    bool compressed = false;             // CompressedData
    bool msb = false;                    // BinaryDataByteOrderMSB / ElementByteOrderMSB: big-endian samples
    std::optional<std::uint64_t> compressed_size;
    std::int64_t header_size = 0;  // HeaderSize: bytes to skip in a data file, -1 = data at its end
    std::string data_file;         // "LOCAL" or a file name relative to the header
    std::uint64_t data_offset = 0; // LOCAL: where the samples start in the header file
    std::uint64_t sample_bytes = 0;  // DimSize product * channels * element size (uncompressed)

    bool local() const { return data_file == "LOCAL" || data_file == "Local" || data_file == "local"; }
};

// The header's problem, worded for "FILE: unreadable header: <what>".
struct HeaderError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

// Longest header line accepted: MetaIO copies string values into 255-byte buffers.
inline constexpr std::size_t max_line_length = 250;

// Reads the header from the start of `in` up to and including its
// ElementDataFile line (the last header line), or throws HeaderError.
Header parse_header(std::istream& in);

}  // namespace fovea::io::metaimage
