# mocap: formats, kinematics, retargeting, the pose pipeline, noise, filters. Eigen only.
file(GLOB POSEMEND_MOCAP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(posemend_mocap STATIC ${POSEMEND_MOCAP_SOURCES})
posemend_unity(posemend_mocap)
target_include_directories(posemend_mocap PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(posemend_mocap PUBLIC posemend_eigen posemend_codegen PRIVATE posemend_warnings)
# Savitzky-Golay's single-channel, multi-channel and streaming paths give the same bits only if
# every product and sum is rounded on its own: the vectoriser turns the contiguous path's
# products into packed multiplies while the strided and ring-buffer paths would be contracted
# into FMAs (mocap/savgol.cpp, tests/test_savgol.cpp).
set_source_files_properties(savgol.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
