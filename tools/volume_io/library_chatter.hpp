// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// ITK's readers (MetaIO, GDCM) report problems, and some read failures, only on std::cerr or std::cout, which
// would break the one-line error rule and stdout pipes: while a LibraryChatter lives it keeps what they say,
// so callers can turn it into an error (or drop it).
#include <iostream>
#include <sstream>
#include <string>

namespace fovea::io {

class LibraryChatter {
public:
    LibraryChatter() : saved_cerr_(std::cerr.rdbuf(text_.rdbuf())), saved_cout_(std::cout.rdbuf(text_.rdbuf())) {}
    ~LibraryChatter() {
        std::cerr.rdbuf(saved_cerr_);
        std::cout.rdbuf(saved_cout_);
    }
    LibraryChatter(const LibraryChatter&) = delete;
    LibraryChatter& operator=(const LibraryChatter&) = delete;
    std::string text() const { return text_.str(); }

private:
    std::ostringstream text_;
    std::streambuf* saved_cerr_;
    std::streambuf* saved_cout_;
};

}  // namespace fovea::io
