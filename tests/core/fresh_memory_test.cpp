// prefault_for_writing: the pages it reports populated are resident before any write, and no
// value changes (a fresh page reads 0, a written one keeps what it holds).
// use_huge_pages_for_the_heap: the heap's next blocks lie in a huge-page mapping, in huge pages.
#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/fresh_memory.h"

using shadeval::prefault_for_writing;

namespace {

size_t resident_pages(void* p, size_t bytes) {
    const size_t page = size_t(sysconf(_SC_PAGESIZE));
    std::vector<unsigned char> v((bytes + page - 1) / page);
    EXPECT_EQ(mincore(p, bytes, v.data()), 0);
    size_t n = 0;
    for (unsigned char c : v) n += (c & 1u);
    return n;
}

struct Mapping {
    size_t bytes;
    void* p;
    explicit Mapping(size_t b)
        : bytes(b),
          p(mmap(nullptr, b, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0)) {}
    ~Mapping() { munmap(p, bytes); }
};

TEST(FreshMemory, PopulatesEveryWholePageBeforeAWrite) {
    const size_t page = size_t(sysconf(_SC_PAGESIZE));
    Mapping m(1024 * page);  // 4 MiB: at least one aligned 2 MiB inside for the huge-page path
    ASSERT_NE(m.p, MAP_FAILED);
    ASSERT_EQ(resident_pages(m.p, m.bytes), 0u);
    // From one byte in: the first and last pages are partial, the 1022 between are whole.
    char* const base = static_cast<char*>(m.p);
    const bool populated = prefault_for_writing(base + 1, m.bytes - 2);
    if (!populated) {
        // Only a kernel without MADV_POPULATE_WRITE (before Linux 5.14) says no here.
        EXPECT_EQ(resident_pages(m.p, m.bytes), 0u);
        GTEST_FAIL() << "MADV_POPULATE_WRITE refused: " << std::strerror(errno);
    }
    EXPECT_GE(resident_pages(m.p, m.bytes), 1022u);
    for (size_t i = 0; i < m.bytes; i += 997) ASSERT_EQ(base[i], 0) << i;
}

TEST(FreshMemory, KeepsWrittenValuesAndRefusesBuffersWithoutAWholePage) {
    const size_t page = size_t(sysconf(_SC_PAGESIZE));
    Mapping m(64 * page);
    ASSERT_NE(m.p, MAP_FAILED);
    auto* const words = static_cast<uint32_t*>(m.p);
    const size_t n = m.bytes / sizeof(uint32_t);
    for (size_t i = 0; i < n / 2; ++i) words[i] = uint32_t(i * 2654435761u);
    EXPECT_TRUE(prefault_for_writing(m.p, m.bytes));
    for (size_t i = 0; i < n / 2; ++i) ASSERT_EQ(words[i], uint32_t(i * 2654435761u)) << i;
    for (size_t i = n / 2; i < n; ++i) ASSERT_EQ(words[i], 0u) << i;
    // Less than a page, or a span that holds no whole page: nothing to ask for.
    EXPECT_FALSE(prefault_for_writing(static_cast<char*>(m.p) + 1, page - 2));
    EXPECT_FALSE(prefault_for_writing(static_cast<char*>(m.p) + page / 2, page));
    EXPECT_FALSE(prefault_for_writing(nullptr, m.bytes));
}

TEST(FreshMemory, AssignPrefaultedEqualsAssign) {
    for (size_t n : {size_t(0), size_t(1), size_t(1000), size_t(3) << 20}) {
        std::vector<uint32_t> a, b{7u, 8u};
        a.assign(n, 0xFFFFFFFFu);
        shadeval::assign_prefaulted(b, n, 0xFFFFFFFFu);
        EXPECT_EQ(a, b) << n;
        std::vector<float> f;
        shadeval::assign_prefaulted(f, n, 0.0f);
        ASSERT_EQ(f.size(), n);
        for (float x : f) ASSERT_EQ(x, 0.0f);
    }
}

// A field of the mapping that holds address a (from /proc/self/smaps: "VmFlags", or a size
// such as "AnonHugePages"), the whole line; "" if none does.
std::string smaps_line_at(uintptr_t a, const std::string& field) {
    std::ifstream smaps("/proc/self/smaps");
    std::string line;
    bool inside = false;
    while (std::getline(smaps, line)) {
        uintptr_t lo = 0, hi = 0;
        char dash = 0;
        std::istringstream head(line);
        if (head >> std::hex >> lo >> dash >> hi && dash == '-') {
            inside = lo <= a && a < hi;
        } else if (inside && line.rfind(field + ":", 0) == 0) {
            return line;
        }
    }
    return "";
}
std::string vm_flags_at(uintptr_t a) {
    return smaps_line_at(a, "VmFlags");
}

// /proc/vmstat's count of huge-page faults that fell back to small pages (-1: unreadable).
long thp_fault_fallbacks() {
    std::ifstream vmstat("/proc/vmstat");
    std::string name;
    long value = 0;
    while (vmstat >> name >> value)
        if (name == "thp_fault_fallback") return value;
    return -1;
}

// The heap grows by about kHugeHeapBytes, and the blocks malloc hands out next lie in a mapping
// marked for huge pages ("hg"); what they hold is what was written.
TEST(FreshMemory, HeapGrowsInHugePages) {
#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SHADEVAL_UNDER_ASAN 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__) || defined(SHADEVAL_UNDER_ASAN)
    // The sanitizer's allocator stands in for malloc's: it refuses mallopt, nothing changes.
    EXPECT_FALSE(shadeval::use_huge_pages_for_the_heap());
    return;
#endif
    const auto before = uintptr_t(sbrk(0));
    ASSERT_TRUE(shadeval::use_huge_pages_for_the_heap());
    // By the pad, less what its top already had free.
    EXPECT_GE(uintptr_t(sbrk(0)) - before, shadeval::kHugeHeapBytes / 2);
    // The next block from the heap's top (larger than any block freed so far) lies in a huge
    // page, written after the mapping was marked. Before the fix the heap's first blocks lay
    // below its first whole huge page, or in one whose first page malloc had written before
    // the madvise: small pages either way (AnonHugePages 0 kB).
    // (Unless the kernel had no huge page to give: THP "never", or a fault that fell back to
    // small pages, counted in /proc/vmstat; neither happens for a range it never saw as
    // eligible.)
    const long fallbacks = thp_fault_fallbacks();
    auto* const first = static_cast<char*>(malloc(100 << 10));
    ASSERT_NE(first, nullptr);
    std::memset(first, 1, 100 << 10);
    EXPECT_NE(vm_flags_at(uintptr_t(first)).find(" hg"), std::string::npos);
    std::ifstream thp("/sys/kernel/mm/transparent_hugepage/enabled");
    std::string modes;
    std::getline(thp, modes);
    if (thp_fault_fallbacks() != fallbacks) {
        std::printf("the kernel had no huge page to give (thp_fault_fallback grew)\n");
    } else if (!modes.empty() && modes.find("[never]") == std::string::npos) {
        const std::string huge = smaps_line_at(uintptr_t(first), "AnonHugePages");
        long kb = 0;
        std::istringstream(huge.substr(huge.find(':') + 1)) >> kb;
        EXPECT_GE(kb, 2048) << huge << " (THP: " << modes << ")";
    }
    free(first);
    std::vector<uint32_t*> blocks;
    for (uint32_t i = 0; i < 20000; ++i) {
        blocks.push_back(static_cast<uint32_t*>(malloc(400)));
        blocks.back()[0] = i * 2654435761u;
    }
    const std::string flags = vm_flags_at(uintptr_t(blocks.back()));
    EXPECT_NE(flags.find(" hg"), std::string::npos) << flags;
    for (uint32_t i = 0; i < blocks.size(); ++i) {
        ASSERT_EQ(blocks[i][0], i * 2654435761u) << i;
        free(blocks[i]);
    }
}

}  // namespace
