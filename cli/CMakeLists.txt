# cli: the posemend command-line tool, one file per command family.
file(GLOB POSEMEND_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(posemend ${POSEMEND_CLI_SOURCES})
posemend_unity(posemend)
# Its own headers through a folder of links (cmake/IncludeRoots.cmake), the libraries' public ones
# through the libraries.
posemend_glob_headers(POSEMEND_CLI_HEADERS cli *.h)
posemend_include_root(posemend PRIVATE ${POSEMEND_CLI_HEADERS})
target_link_libraries(posemend PRIVATE posemend_train posemend_infer posemend_mocap posemend_warnings)
target_compile_definitions(posemend PRIVATE POSEMEND_CONFIG_DIR="${PROJECT_SOURCE_DIR}/configs")
# posemend view serves the page the viewer target builds (infer/viewer/CMakeLists.txt).
get_target_property(POSEMEND_VIEWER_OUT posemend_viewer POSEMEND_VIEWER_OUT)
add_dependencies(posemend posemend_viewer)
target_compile_definitions(posemend PRIVATE POSEMEND_VIEWER_DIR="${POSEMEND_VIEWER_OUT}")
# Installed beside the default model (infer/CMakeLists.txt puts it in DATADIR/posemend), which
# `denoise` and `stream` find from the executable's place when --model is omitted.
include(GNUInstallDirs)
install(TARGETS posemend RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
