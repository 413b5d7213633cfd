// Fresh memory, mapped before it is written: a large new buffer (a render's output images)
// costs a page fault for each 4 KiB page on first touch, and on the virtual machines these
// renders run on a fault costs about 8 us (measured: 10.2 ms to first-write 5 MiB, 5.5 ms when
// the pages are populated by one madvise call first). prefault_for_writing asks the kernel
// for the pages of [data, data + bytes) in one call, so that the writes that follow do not
// fault. It changes no value: the pages come zero-filled, as a first touch would give them.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <malloc.h>
#include <sys/mman.h>
#include <unistd.h>

namespace shadeval {

// True when the whole pages inside [data, data + bytes) were populated; false when there are
// none (a small buffer) or the kernel cannot (MADV_POPULATE_WRITE is Linux 5.14): then the
// first writes fault as usual, slower but the same.
inline bool prefault_for_writing(void* data, size_t bytes) {
#ifdef MADV_POPULATE_WRITE
    constexpr int kPopulateWrite = MADV_POPULATE_WRITE;
#else
    constexpr int kPopulateWrite = 23;  // Linux's value, for older headers
#endif
    const long page = sysconf(_SC_PAGESIZE);
    if (page <= 0 || data == nullptr) return false;
    const uintptr_t p = uintptr_t(page);
    const uintptr_t begin = (uintptr_t(data) + p - 1) / p * p;
    const uintptr_t end = (uintptr_t(data) + bytes) / p * p;
    if (end <= begin) return false;
    // Huge pages where a whole aligned 2 MiB lies inside (fewer, larger first touches).
    constexpr uintptr_t kHuge = uintptr_t(2) << 20;
    const uintptr_t hbegin = (begin + kHuge - 1) / kHuge * kHuge, hend = end / kHuge * kHuge;
    if (hbegin < hend) madvise(reinterpret_cast<void*>(hbegin), hend - hbegin, MADV_HUGEPAGE);
    return madvise(reinterpret_cast<void*>(begin), end - begin, kPopulateWrite) == 0;
}

// v.assign(n, value) for an empty v, its storage populated first (prefault_for_writing).
template <typename T>
void assign_prefaulted(std::vector<T>& v, size_t n, const T& value) {
    v.clear();
    v.reserve(n);
    prefault_for_writing(v.data(), n * sizeof(T));
    v.assign(n, value);
}

// The heap's next kHugeHeapBytes of growth in huge pages: a process calls this once, first
// thing (before its threads start). The set-up's allocations (a scene's JSON, a mesh's
// arrays, the BVH and the grids) are mostly small blocks on the heap, whose first touches
// cost a page fault per 4 KiB, and whose memory malloc would hand back to the kernel (and
// fault in again) as blocks are freed. This grows the heap by that much at once (M_TOP_PAD:
// an address range, not memory, and kept rather than trimmed) and marks the new range
// MADV_HUGEPAGE, so that its pages come 2 MiB at a time. The heap's free top below the first
// whole huge page stays allocated (at most 2 MiB of addresses, a page of each 64 KiB block
// touched): the heap starts anywhere within a huge page, and a small mesh's whole set-up
// fitted below it, in small pages (measured, a mesh of 10^3 triangles: 81-87 page faults in
// the BVH and grids and 4-278 in the outputs, by where the heap started; now 4 and 4). It
// changes no value; where the kernel gives no huge pages (THP "never") only the padding
// stays. False when the heap did not grow or the range could not be marked.
inline constexpr size_t kHugeHeapBytes = size_t(256) << 20;
inline bool use_huge_pages_for_the_heap() {
    if (mallopt(M_TOP_PAD, int(kHugeHeapBytes)) != 1) return false;
    // Blocks below the mmap threshold come from the heap: allocate until it grows (by the
    // pad), then until the blocks reach the first whole huge page; free only those past it,
    // back into its top.
    constexpr size_t kBlock = size_t(64) << 10;
    const auto before = uintptr_t(sbrk(0));
    std::vector<void*> held;
    while (uintptr_t(sbrk(0)) == before && held.size() < 4096) held.push_back(malloc(kBlock));
    const auto after = uintptr_t(sbrk(0));
    constexpr uintptr_t kHuge = uintptr_t(2) << 20;
    uintptr_t from = (before + kHuge - 1) / kHuge * kHuge;
    // A page written before the madvise keeps its huge page in small pages: the new top's
    // header, just past the last block, when that lies beyond the first boundary.
    if (uintptr_t(held.back()) + kBlock + 64 >= from) from += kHuge;
    if (!(after > from)) {
        for (void* p : held) free(p);
        return false;
    }
    const bool marked = madvise(reinterpret_cast<void*>(from), after - from, MADV_HUGEPAGE) == 0;
    // At most 4 MiB to the boundary: 64 blocks, and a few more for free blocks found below.
    for (int more = 0; more < 128 && uintptr_t(held.back()) + kBlock < from; ++more)
        held.push_back(malloc(kBlock));
    for (void* p : held)
        if (uintptr_t(p) >= from) free(p);  // the rest stay: the small pages' free space
    return marked;
}

}  // namespace shadeval
