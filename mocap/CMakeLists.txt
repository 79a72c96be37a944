# mocap: formats, kinematics, retargeting, the pose pipeline, noise, filters. core and Eigen only:
# its include root (cmake/IncludeRoots.cmake) holds its own headers, and it sees core's, so an
# include of nn/, infer/ or train/ fails to compile.
file(GLOB POSEMEND_MOCAP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
posemend_glob_headers(POSEMEND_MOCAP_HEADERS mocap *.h)
add_library(posemend_mocap STATIC ${POSEMEND_MOCAP_SOURCES})
posemend_unity(posemend_mocap)
posemend_include_root(posemend_mocap PUBLIC ${POSEMEND_MOCAP_HEADERS})
target_link_libraries(posemend_mocap PUBLIC posemend_core posemend_eigen posemend_codegen PRIVATE posemend_warnings)
# Savitzky-Golay's single-channel, multi-channel and streaming paths give the same bits only if
# every product and sum is rounded on its own: the vectoriser turns the contiguous path's
# products into packed multiplies while the strided and ring-buffer paths would be contracted
# into FMAs (mocap/savgol.cpp, tests/test_savgol.cpp).
set_source_files_properties(savgol.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
