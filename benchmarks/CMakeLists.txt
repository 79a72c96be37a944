# Benchmarks: plain executables that compare against a baseline in the same run and print ratios.
file(GLOB POSEMEND_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
# Their own headers and the walking figure of the tests, through a folder of links
# (cmake/IncludeRoots.cmake); the libraries' public headers through the libraries.
posemend_glob_headers(POSEMEND_BENCH_HEADERS benchmarks *.h)
posemend_link_headers(POSEMEND_BENCH_ROOT posemend_benchmarks ${POSEMEND_BENCH_HEADERS} tests/support/walking_figure.h)
foreach(src ${POSEMEND_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE posemend_train posemend_infer posemend_mocap posemend_warnings)
  target_include_directories(${name} PRIVATE ${POSEMEND_BENCH_ROOT})
  target_compile_definitions(${name} PRIVATE POSEMEND_SHARED_DEFAULT="${PROJECT_SOURCE_DIR}/../shared" POSEMEND_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
