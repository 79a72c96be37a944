# mocap: formats, kinematics, retargeting, the pose pipeline, noise, filters. Eigen (and OpenMP) only.
file(GLOB POSEMEND_MOCAP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(posemend_mocap STATIC ${POSEMEND_MOCAP_SOURCES})
target_include_directories(posemend_mocap PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(posemend_mocap PUBLIC posemend_eigen posemend_openmp posemend_codegen PRIVATE posemend_warnings)
