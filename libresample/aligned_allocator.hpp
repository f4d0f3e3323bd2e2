// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
// Sample buffers aligned for SIMD so FFTW plans made on aligned scratch arrays
// can run on any volume with the new-array interface.
//
// Value-initialisation (vector(n), resize(n)) default-initialises instead:
// trivial types such as float are left unset, so a buffer that will be
// overwritten whole is not written twice (a zero fill of a fresh 63 MB
// output runs on one thread and takes each page fault there: 20 ms of R5's
// 60 ms). Ask for zeros explicitly: vector(n, 0.0f), assign(n, 0.0f).
// std::complex still zeroes itself (its default constructor does).
#include <cstddef>
#include <new>
#include <sys/mman.h>
#include <type_traits>
#include <utility>
#include <vector>

namespace fovea {

inline constexpr std::size_t simd_alignment = 64;

template <class T>
struct AlignedAllocator {
    using value_type = T;
    AlignedAllocator() noexcept = default;
    template <class U>
    AlignedAllocator(const AlignedAllocator<U>&) noexcept {}
    // Volumes (large buffers) sit on 2 MiB boundaries and ask for transparent huge pages: first touching a
    // fresh 28 MB volume otherwise costs 7000 page faults, a third of reading an int16 file (measured with
    // perf). Where THP is off the advice is ignored.
    T* allocate(std::size_t n) {
        const std::size_t bytes = n * sizeof(T);
        if (bytes < huge_threshold) return static_cast<T*>(::operator new(bytes, std::align_val_t{simd_alignment}));
        void* p = ::operator new(bytes, std::align_val_t{huge_page});
        ::madvise(p, bytes / huge_page * huge_page, MADV_HUGEPAGE);
        return static_cast<T*>(p);
    }
    void deallocate(T* p, std::size_t n) noexcept {
        ::operator delete(p, std::align_val_t{n * sizeof(T) < huge_threshold ? simd_alignment : huge_page});
    }
    static constexpr std::size_t huge_page = std::size_t(2) << 20, huge_threshold = std::size_t(4) << 20;
    template <class U>
    void construct(U* p) noexcept(std::is_nothrow_default_constructible_v<U>) { ::new (static_cast<void*>(p)) U; }
    template <class U, class... Args>
    void construct(U* p, Args&&... args) { ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...); }
    template <class U>
    bool operator==(const AlignedAllocator<U>&) const noexcept { return true; }
};

template <class T>
using AlignedVector = std::vector<T, AlignedAllocator<T>>;

}  // namespace fovea
