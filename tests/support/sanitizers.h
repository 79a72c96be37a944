// What the sanitizer builds cannot run, for the tests that must skip there.
#pragma once

// POSEMEND_TEST_ASAN: 1 in a build with AddressSanitizer, GCC's (__SANITIZE_ADDRESS__) or clang's
// (__has_feature; clang 14 does not define GCC's macro).
#if defined(__SANITIZE_ADDRESS__)
#define POSEMEND_TEST_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define POSEMEND_TEST_ASAN 1
#endif
#endif
#ifndef POSEMEND_TEST_ASAN
#define POSEMEND_TEST_ASAN 0
#endif
