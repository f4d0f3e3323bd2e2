// SPDX-License-Identifier: GPL-3.0-or-later
#include "tools/volume_io/metaimage_header.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <set>
#include <string_view>

// Why each rule exists (ITK 5.2 MetaIO, metaUtils.cxx MET_Read and metaObject.cxx/metaImage.cxx M_Read):
// - A key ends at the first '=' OR ':'; leading white space (even newlines) is skipped and the
//   value may start after any run of '=', ':' and blanks, on a later line if the line ends first.
//   fovea's first checks looked for '=' only, so "NDims: 60" passed them.
// - Arrays "depending on NDims" read NDims numbers with operator>>, across line ends, and
//   M_Read copies them into fixed members: CenterOfRotation copies all NDims values into
//   m_CenterOfRotation[10] without a bound, so NDims > 10 overwrites the rest of the MetaImage
//   object (pointers included) with numbers from the file or with stale heap contents of the
//   field record (which depend on earlier reads in the same process). That was the fuzzer's
//   "state-dependent" heap corruption; "NDims: 60" with a long CenterOfRotation crashes at once.
// - A line without a separator makes MetaIO look for the next '=' or ':' on the following lines,
//   so its view of the header slips by a line: past the ElementDataFile line where fovea's first
//   checks stopped, MetaIO went on reading the sample data as header lines ("Name = <450 bytes>"
//   in the data aborted in a fortified strcpy; "NDims = 60" there re-armed the overwrite above).
// - String values are read up to 500 bytes and strcpy'd into 255-byte members.
// So: one "Key = value" per line, '=' the separator, NDims 1..3 before anything that depends on
// it, exactly the right count of numbers on the line, string values short, no control bytes.

namespace fovea::io::metaimage {
namespace {

enum class Kind {
    text,              // free text (Comment, Name, ...)
    object_type,       // must say Image (checked after the whole header, see parse_header)
    orientation,       // AnatomicalOrientation: NDims letters of RLAPSI (or ?)
    boolean,           // True / False
    ndims,             // 1..3
    integer,           // one integer in [low, high]
    number,            // one finite number
    four_numbers,      // Color: 4 finite numbers
    axis_numbers,      // NDims finite numbers
    axis_integers,     // NDims integers (SequenceID)
    dim_size,          // NDims integers >= 0
    matrix,            // NDims * NDims finite numbers
    element_type,      // a scalar MET_ type
    data_file,         // LOCAL or one file name; ends the header
};

struct Field {
    std::string_view key;
    Kind kind;
    std::int64_t low = 0, high = 0;  // Kind::integer only
};

constexpr std::int64_t int_max = std::numeric_limits<int>::max();

// Every field MetaIO's MetaImage reader knows (MetaObject::M_SetupReadFields and
// MetaImage::M_SetupReadFields of ITK 5.2). Any other key is read by MetaIO as a string
// (ITK puts it in the metadata dictionary): harmless, so such lines are accepted as metadata.
constexpr Field fields[] = {
    {"Comment", Kind::text},
    {"AcquisitionDate", Kind::text},
    {"ObjectType", Kind::object_type},
    {"ObjectSubType", Kind::text},
    {"NDims", Kind::ndims},
    {"Name", Kind::text},
    {"ID", Kind::integer, -int_max, int_max},
    {"ParentID", Kind::integer, -int_max, int_max},
    {"CompressedData", Kind::boolean},
    {"CompressedDataSize", Kind::integer, 0, std::int64_t(1) << 53},
    {"BinaryData", Kind::boolean},
    {"ElementByteOrderMSB", Kind::boolean},
    {"BinaryDataByteOrderMSB", Kind::boolean},
    {"Color", Kind::four_numbers},
    {"Position", Kind::axis_numbers},
    {"Origin", Kind::axis_numbers},
    {"Offset", Kind::axis_numbers},
    {"TransformMatrix", Kind::matrix},
    {"Rotation", Kind::matrix},
    {"Orientation", Kind::matrix},
    {"CenterOfRotation", Kind::axis_numbers},
    {"DistanceUnits", Kind::text},
    {"AnatomicalOrientation", Kind::orientation},
    {"ElementSpacing", Kind::axis_numbers},
    {"DimSize", Kind::dim_size},
    {"HeaderSize", Kind::integer, -1, int_max},
    {"Modality", Kind::text},
    {"ImagePosition", Kind::axis_numbers},
    {"SequenceID", Kind::axis_integers},
    {"ElementMin", Kind::number},
    {"ElementMax", Kind::number},
    {"ElementNumberOfChannels", Kind::integer, 1, 4096},
    {"ElementSize", Kind::axis_numbers},
    {"ElementNBits", Kind::integer, 0, 64},
    {"ElementToIntensityFunctionSlope", Kind::number},
    {"ElementToIntensityFunctionOffset", Kind::number},
    {"ElementType", Kind::element_type},
    {"ElementDataFile", Kind::data_file},
};

// The scalar element types and their sizes in the file (MetaIO's MET_ValueTypeSize).
constexpr std::pair<std::string_view, int> element_types[] = {
    {"MET_CHAR", 1},      {"MET_UCHAR", 1},         {"MET_SHORT", 2}, {"MET_USHORT", 2},
    {"MET_INT", 4},       {"MET_UINT", 4},          {"MET_LONG", 4},  {"MET_ULONG", 4},
    {"MET_LONG_LONG", 8}, {"MET_ULONG_LONG", 8},    {"MET_FLOAT", 4}, {"MET_DOUBLE", 8},
};

constexpr int max_header_lines = 1000;

bool is_blank(char c) { return c == ' ' || c == '\t'; }

std::string_view trim(std::string_view s) {
    while (!s.empty() && is_blank(s.front())) s.remove_prefix(1);
    while (!s.empty() && is_blank(s.back())) s.remove_suffix(1);
    return s;
}

std::vector<std::string_view> words(std::string_view s) {
    std::vector<std::string_view> out;
    for (std::size_t i = 0; i < s.size();) {
        while (i < s.size() && is_blank(s[i])) ++i;
        std::size_t j = i;
        while (j < s.size() && !is_blank(s[j])) ++j;
        if (j > i) out.push_back(s.substr(i, j - i));
        i = j;
    }
    return out;
}

// operator>> takes one leading '+', from_chars none: drop it, refuse "+-1" and "++1".
bool strip_plus(std::string_view& w) {
    if (w.empty() || w.front() != '+') return true;
    w.remove_prefix(1);
    return !w.empty() && w.front() != '+' && w.front() != '-';
}

// The integer syntax both fovea and operator>> read the same way: [+-]digits.
std::optional<std::int64_t> parse_integer(std::string_view w) {
    if (!strip_plus(w)) return std::nullopt;
    std::int64_t v = 0;
    const auto [end, ec] = std::from_chars(w.data(), w.data() + w.size(), v);
    if (ec != std::errc() || end != w.data() + w.size()) return std::nullopt;
    return v;
}

// Decimal numbers as operator>> reads them ([+-]digits[.digits][e[+-]digits]); no inf, nan or
// hex (from_chars would take those, operator>> would not), and the value must be finite.
std::optional<double> parse_number(std::string_view w) {
    if (!strip_plus(w)) return std::nullopt;
    const bool plain = !w.empty() && std::all_of(w.begin(), w.end(), [](char c) {
        return (c >= '0' && c <= '9') || c == '.' || c == 'e' || c == 'E' || c == '-' || c == '+';
    });
    if (!plain) return std::nullopt;
    double v = 0;
    const auto [end, ec] = std::from_chars(w.data(), w.data() + w.size(), v);
    if (ec != std::errc() || end != w.data() + w.size() || !std::isfinite(v)) return std::nullopt;
    return v;
}

// Built by appending: GCC 12 at -O3 warns falsely (-Wrestrict) on "\"" + std::string(s) + "\"".
std::string quoted(std::string_view s) {
    std::string out;
    out.reserve(s.size() + 2);
    out.push_back('"');
    out.append(s);
    out.push_back('"');
    return out;
}

class Parser {
public:
    explicit Parser(std::istream& in) : in_(in) {}

    Header run() {
        std::string line;
        for (int n = 1;; ++n) {
            if (n > max_header_lines)
                fail("MetaImage header has no ElementDataFile line in its first " + std::to_string(max_header_lines) + " lines");
            if (!std::getline(in_, line)) fail("MetaImage header has no ElementDataFile line");
            line_ = n;
            if (line.size() > max_line_length)
                throw HeaderError("MetaImage header line " + std::to_string(n) + " is longer than " +
                                  std::to_string(max_line_length) + " characters");
            if (!line.empty() && line.back() == '\r') line.pop_back();  // CRLF files
            check_bytes(line);
            if (trim(line).empty()) continue;  // MetaIO skips blank lines too
            if (read_line(line)) break;
        }
        finish();
        return header_;
    }

private:
    [[noreturn]] void fail(const std::string& what) const { throw HeaderError(what); }
    std::string at_line() const { return "MetaImage header line " + std::to_string(line_); }

    void check_bytes(const std::string& line) const {
        for (unsigned char c : line) {
            if (c == 0) fail(at_line() + " holds a NUL byte");
            if ((c < 0x20 && c != '\t') || c == 0x7f) fail(at_line() + " holds a control character");
        }
    }

    // One "Key = value" line; true once the ElementDataFile line ended the header.
    bool read_line(const std::string& line) {
        const auto eq = line.find('=');
        if (eq == std::string::npos) fail(at_line() + " is not \"Key = value\"");
        const std::string_view key = trim(std::string_view(line).substr(0, eq));
        const std::string_view value = trim(std::string_view(line).substr(eq + 1));
        if (key.empty()) fail(at_line() + " has no key before '='");
        // MetaIO ends a key at ':' as well: "NDims: 60 =" would be NDims to MetaIO.
        if (key.find(':') != std::string_view::npos) fail(at_line() + " has ':' in its key " + quoted(key));
        for (unsigned char c : key)
            if (c >= 0x80) fail(at_line() + " has a non-ASCII key");
        const Field* field = find(key);
        if (!field) {
            // Metadata: MetaIO would skip a leading run of '=' and ':' (or take the next line
            // for an empty value) and so read another value than the one written.
            check_text_value(key, value);
            return false;
        }
        if (!seen_.insert(std::string(key)).second) fail("MetaImage header has a second " + quoted(key) + " line");
        const bool needs_ndims = field->kind == Kind::axis_numbers || field->kind == Kind::axis_integers ||
                                 field->kind == Kind::dim_size || field->kind == Kind::matrix ||
                                 field->kind == Kind::orientation;
        if (needs_ndims && header_.ndims == 0) fail("MetaImage " + std::string(key) + " comes before NDims");
        read_value(*field, value);
        if (field->kind != Kind::data_file) return false;
        const auto offset = in_.tellg();
        header_.data_offset = offset < 0 ? 0 : std::uint64_t(offset);
        return true;
    }

    static const Field* find(std::string_view key) {
        for (const Field& f : fields)
            if (f.key == key) return &f;
        return nullptr;
    }

    void check_text_value(std::string_view key, std::string_view value) const {
        if (value.empty()) fail("MetaImage " + std::string(key) + " has no value");
        if (value.front() == '=' || value.front() == ':') fail("MetaImage " + std::string(key) + " value starts with '" + value.front() + "'");
    }

    void read_value(const Field& f, std::string_view value) {
        const std::string key(f.key);
        const std::vector<std::string_view> w = words(value);
        switch (f.kind) {
            case Kind::text: check_text_value(key, value); break;
            case Kind::object_type:
                check_text_value(key, value);
                object_type_ = std::string(value);
                break;
            case Kind::orientation: read_orientation(value); break;
            case Kind::boolean: {
                static const std::set<std::string_view> truth{"True", "true", "TRUE", "1"}, falsity{"False", "false", "FALSE", "0"};
                if (w.size() != 1 || (!truth.count(w[0]) && !falsity.count(w[0]))) fail("MetaImage " + key + " must be True or False");
                const bool v = truth.count(w[0]) > 0;
                if (key == "CompressedData") header_.compressed = v;
                if (key == "BinaryDataByteOrderMSB" || key == "ElementByteOrderMSB") header_.msb = v;
                if (key == "BinaryData" && !v) fail("MetaImage ASCII sample data (BinaryData = False) are not supported");
                break;
            }
            case Kind::ndims: read_ndims(w); break;
            case Kind::integer: {
                const auto v = w.size() == 1 ? parse_integer(w[0]) : std::nullopt;
                if (!v || *v < f.low || *v > f.high)
                    fail("MetaImage " + key + " must be an integer from " + std::to_string(f.low) + " to " + std::to_string(f.high));
                if (key == "CompressedDataSize") header_.compressed_size = std::uint64_t(*v);
                if (key == "HeaderSize") header_.header_size = *v;
                if (key == "ElementNumberOfChannels") header_.channels = int(*v);
                break;
            }
            case Kind::number: read_numbers(key, w, 1, ""); break;
            case Kind::four_numbers: read_numbers(key, w, 4, ""); break;
            case Kind::axis_numbers: read_numbers(key, w, header_.ndims, " (NDims = " + std::to_string(header_.ndims) + ")"); break;
            case Kind::matrix:
                read_numbers(key, w, header_.ndims * header_.ndims, " (NDims = " + std::to_string(header_.ndims) + ")");
                break;
            case Kind::axis_integers:
                if (int(w.size()) != header_.ndims || !std::all_of(w.begin(), w.end(), [](auto x) {
                        const auto v = parse_integer(x);
                        return v && *v >= -int_max && *v <= int_max;
                    }))
                    fail("MetaImage " + key + " must be " + std::to_string(header_.ndims) + " integers (NDims = " +
                         std::to_string(header_.ndims) + ")");
                break;
            case Kind::dim_size: read_dim_size(w); break;
            case Kind::element_type: read_element_type(w); break;
            case Kind::data_file: read_data_file(value); break;
        }
    }

    void read_ndims(const std::vector<std::string_view>& w) {
        // (Wording kept from fovea's first check, which tests and users already match.)
        for (auto x : w) {
            const auto v = parse_integer(x);
            if (!v || *v < 1) fail("MetaImage NDims must be positive integers");
        }
        const auto v = w.size() == 1 ? parse_integer(w[0]) : std::nullopt;
        if (!v || *v > 3) fail("MetaImage NDims must be 1, 2 or 3");
        header_.ndims = int(*v);
    }

    void read_dim_size(const std::vector<std::string_view>& w) {
        for (auto x : w) {
            const auto v = parse_integer(x);
            // (a size of 0 passes here: the geometry check names its axis)
            if (!v || *v < 0 || *v > int_max) fail("MetaImage DimSize must be whole numbers below 2^31");
            header_.dim_size.push_back(*v);
        }
        // MetaIO reads NDims numbers whatever the line holds, running into the next lines.
        if (int(w.size()) != header_.ndims)
            fail("MetaImage DimSize has " + std::to_string(w.size()) + " sizes for NDims = " + std::to_string(header_.ndims));
    }

    void read_numbers(const std::string& key, const std::vector<std::string_view>& w, int count, const std::string& why) const {
        if (int(w.size()) != count || !std::all_of(w.begin(), w.end(), [](auto x) { return parse_number(x).has_value(); }))
            fail("MetaImage " + key + " must be " + std::to_string(count) + (count == 1 ? " finite number" : " finite numbers") + why);
    }

    void read_orientation(std::string_view value) const {
        const bool letters = std::all_of(value.begin(), value.end(), [](char c) { return std::string_view("RLAPSI?").find(c) != std::string_view::npos; });
        if (!letters || int(value.size()) != header_.ndims)
            fail("MetaImage AnatomicalOrientation must be " + std::to_string(header_.ndims) + " letters of R, L, A, P, S, I");
    }

    void read_element_type(const std::vector<std::string_view>& w) {
        for (const auto& [name, size] : element_types)
            if (w.size() == 1 && w[0] == name) {
                header_.element_type = std::string(name);
                element_size_ = size;
                return;
            }
        fail("MetaImage ElementType " + quoted(w.empty() ? std::string_view() : w[0]) +
             " is not a scalar type (MET_CHAR, MET_UCHAR, ... MET_FLOAT, MET_DOUBLE)");
    }

    void read_data_file(std::string_view value) {
        // One data file or LOCAL; MetaIO's file patterns (%d) and LISTs can make it loop over
        // millions of names (a hang found by fuzzing), so fovea does not read them.
        if (value.empty()) fail("MetaImage ElementDataFile has no value");
        if (value.find('%') != std::string_view::npos || value.substr(0, 4) == "LIST")
            fail("MetaImage ElementDataFile patterns and lists are not supported (one data file, or LOCAL)");
        header_.data_file = std::string(value);
    }

    // Whole-header checks, after its last line.
    void finish() {
        if (header_.ndims == 0) fail("MetaImage header has no NDims line");
        if (header_.dim_size.empty()) fail("MetaImage header has no DimSize line");
        if (header_.element_type.empty()) fail("MetaImage header has no ElementType line");
        if (!object_type_.empty() && object_type_ != "Image")
            fail("MetaImage ObjectType is " + quoted(object_type_) + ", not \"Image\"");
        if (header_.local() && header_.header_size != 0)
            fail("MetaImage HeaderSize is only supported with a separate ElementDataFile");
        std::uint64_t bytes = std::uint64_t(element_size_) * std::uint64_t(header_.channels);
        for (std::int64_t s : header_.dim_size)
            if (__builtin_mul_overflow(bytes, std::uint64_t(s), &bytes)) fail("MetaImage DimSize overflows the sample data size");
        header_.sample_bytes = bytes;
    }

    std::istream& in_;
    Header header_;
    std::set<std::string> seen_;
    std::string object_type_;
    int element_size_ = 0;
    int line_ = 0;
};

}  // namespace

Header parse_header(std::istream& in) { return Parser(in).run(); }

}  // namespace fovea::io::metaimage
