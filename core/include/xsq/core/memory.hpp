// Memory hints for the large tables of big environments.
#pragma once

#include <cstddef>

namespace xsq {

// Asks the kernel to back the whole 2 MB pages inside [p, p + bytes) with huge pages
// (madvise(MADV_HUGEPAGE) on Linux; nothing elsewhere, nothing below 4 MB). Call it before the
// memory is first written. Only a hint: a refusal changes nothing but speed. On a map of 10^6
// states the Q-table and the neighbourhood headers are 64 and 128 MB, and a step reads rows
// 64 KB apart: with 4 KB pages nearly every row is a TLB miss.
void advise_huge_pages(void* p, size_t bytes);

}  // namespace xsq
