# nn: layers, losses, optimisers, models. core and Eigen only (its threads are its own:
# nn/threads.h): its include root (cmake/IncludeRoots.cmake) holds its own headers, and it sees
# core's, so an include of mocap/, infer/ or train/ fails to compile. The kernels' .inc files are
# private (nn's sources only).
file(GLOB POSEMEND_NN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
posemend_glob_headers(POSEMEND_NN_HEADERS nn *.h)
posemend_glob_headers(POSEMEND_NN_PRIVATE_HEADERS nn *.inc)
# The per-instruction-set kernels (nn/kernels.h): *_avx2.cpp, *_avx512.cpp and *_avx512bf16.cpp
# get their set's flags and exist on x86 only; every other file keeps the build's baseline flags.
posemend_isa_sources(POSEMEND_NN_SOURCES)
add_library(posemend_nn STATIC ${POSEMEND_NN_SOURCES})
posemend_unity(posemend_nn)
posemend_include_root(posemend_nn PUBLIC ${POSEMEND_NN_HEADERS})
posemend_include_root(posemend_nn PRIVATE ${POSEMEND_NN_PRIVATE_HEADERS})
target_link_libraries(posemend_nn PUBLIC posemend_core posemend_eigen posemend_codegen PRIVATE posemend_warnings)
if(POSEMEND_X86_KERNELS)
  target_compile_definitions(posemend_nn PRIVATE POSEMEND_X86_KERNELS)
endif()
# Same arithmetic on every path for the elementwise kernels (nn/elementwise.inc): no FMA
# contraction, and sqrt without errno so that it vectorises.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/kernels.cpp PROPERTIES
  COMPILE_OPTIONS "-ffp-contract=off;-fno-math-errno")
