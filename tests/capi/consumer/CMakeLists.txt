# A consumer of an installed libposemend: find_package(posemend) and a C99 program against the
# one header. tests/test_capi.cpp (CApiInstall) installs the build into a temporary prefix,
# configures this project with -DCMAKE_PREFIX_PATH=<prefix>, builds it and runs it.
cmake_minimum_required(VERSION 3.25)
project(posemend_consumer LANGUAGES C)
find_package(posemend REQUIRED)
add_executable(consumer main.c)
set_target_properties(consumer PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(consumer PRIVATE -Wall -Wextra -Wpedantic -Werror)
target_link_libraries(consumer PRIVATE posemend::posemend m)  # m: sin, isfinite in main.c
