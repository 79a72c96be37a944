// The process's allocator policy for the batch commands (cli/main.cpp, and the benchmarks that
// time what those commands do: benchmarks/bench_convert.cpp, benchmarks/bench_prepare.cpp).
#pragma once

namespace posemend {

// Keeps the memory the process frees for its next allocations instead of handing it back to the
// operating system. With glibc's defaults every buffer above its mmap threshold (128 KiB at
// first) is a fresh mapping: converting trial after trial then maps, zero-fills and faults in new
// pages for each trial's motion, tracks and poses, and frees them again. On the Zen 5 virtual
// machine on 2026-12-25 those page faults were most of the conversion's time: bench_convert,
// which times both, ran at 149,000 frames/s end to end with the defaults (kinematics 294,000,
// retargeting 642,000) and at 387,000 (1,131,000 and 5,438,000) with freed memory kept (README
// "Conversion throughput"). glibc only
// (mallopt: mmap threshold 32 MiB, its largest, and no trimming); elsewhere it does nothing.
// The price: the process keeps its peak heap until it exits, which a command that runs once and
// exits can afford. The library never calls it (the host application owns its allocator).
void keep_freed_memory();

}  // namespace posemend
