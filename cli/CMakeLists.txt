# cli: the posemend command-line tool, one file per command family.
file(GLOB POSEMEND_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(posemend ${POSEMEND_CLI_SOURCES})
target_link_libraries(posemend PRIVATE posemend_train posemend_infer posemend_mocap posemend_warnings)
target_compile_definitions(posemend PRIVATE POSEMEND_CONFIG_DIR="${PROJECT_SOURCE_DIR}/configs")
