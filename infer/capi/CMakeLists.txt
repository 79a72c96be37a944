# libposemend: the C ABI (infer/posemend.h) as a shared library for engines. Built from this
# folder only (infer/CMakeLists.txt globs infer/*.cpp, not infer/capi/). Links posemend_runtime
# (which brings mocap and nn) and so no HDF5: it opens deployment artifacts (infer/artifact.h);
# never posemend_train (tests/test_capi.cpp checks with readelf that no libhdf5 is needed).
# Only the posemend_* C functions are exported: hidden visibility for our code, and a version
# script that also hides everything the static libraries bring in.
#
# The target is posemend_shared (the name `posemend` is the command-line tool's); its file is
# libposemend.so and its installed, imported name is posemend::posemend.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

add_library(posemend_shared SHARED ${CMAKE_CURRENT_SOURCE_DIR}/posemend_c.cpp)
target_link_libraries(posemend_shared PRIVATE posemend_runtime posemend_warnings)
# Its one public header, through a folder of links (cmake/IncludeRoots.cmake) in the build tree as
# where it is installed: `#include "posemend.h"`, nothing else of infer/.
posemend_link_headers(_posemend_shared_root posemend_shared.public infer/posemend.h)
target_include_directories(posemend_shared PUBLIC
  $<BUILD_INTERFACE:${_posemend_shared_root}/infer>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_definitions(posemend_shared PRIVATE POSEMEND_BUILDING POSEMEND_VERSION_STRING="${PROJECT_VERSION}")
set_target_properties(posemend_shared PROPERTIES
  OUTPUT_NAME posemend
  EXPORT_NAME posemend
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}
  C_VISIBILITY_PRESET hidden
  CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON
  PUBLIC_HEADER ${PROJECT_SOURCE_DIR}/infer/posemend.h
  INSTALL_RPATH "$ORIGIN")
if(WIN32)
  # posemend.dll, the name DllImport("posemend") looks for, and self-contained: the C++ runtime,
  # libgcc and winpthread linked in, so that only Windows' own DLLs are needed beside it.
  set_target_properties(posemend_shared PROPERTIES PREFIX "")
  target_link_options(posemend_shared PRIVATE -static)
elseif(NOT APPLE)
  set(_posemend_map ${CMAKE_CURRENT_BINARY_DIR}/posemend.map)
  file(WRITE ${_posemend_map} "{\n  global: posemend_*;\n  local: *;\n};\n")
  target_link_options(posemend_shared PRIVATE "LINKER:--version-script=${_posemend_map}")
  # Every symbol resolved at link time, except in the clang sanitizer build (POSEMEND_FUZZ), where
  # the sanitizer runtimes live in the executable that loads the library.
  if(NOT POSEMEND_FUZZ)
    target_link_options(posemend_shared PRIVATE "LINKER:--no-undefined")
  endif()
  set_property(TARGET posemend_shared APPEND PROPERTY LINK_DEPENDS ${_posemend_map})
endif()

install(TARGETS posemend_shared EXPORT posemendTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  PUBLIC_HEADER DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES ${PROJECT_SOURCE_DIR}/infer/Posemend.cs DESTINATION ${CMAKE_INSTALL_DATADIR}/posemend)
install(EXPORT posemendTargets NAMESPACE posemend:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/posemend)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/posemendConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/posemendConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/posemend)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/posemendConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/posemendConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/posemendConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/posemend)
# The same imported name inside this build tree.
add_library(posemend::posemend ALIAS posemend_shared)

# tests/test_capi.cpp links the shared library. tests/CMakeLists.txt (added after this folder)
# makes its executable, posemend_tests; a deferred call at the end of the top-level directory adds the
# link and what the test needs to know.
function(posemend_capi_wire_test)
  if(TARGET posemend_tests)
    target_link_libraries(posemend_tests PRIVATE posemend_shared)
    target_compile_definitions(posemend_tests PRIVATE
      POSEMEND_CAPI_LIBRARY="$<TARGET_FILE:posemend_shared>"
      POSEMEND_CAPI_LIBRARY_DIR="$<TARGET_FILE_DIR:posemend_shared>"
      POSEMEND_CAPI_BUILD_DIR="${PROJECT_BINARY_DIR}"
      POSEMEND_CMAKE_COMMAND="${CMAKE_COMMAND}"
      POSEMEND_C_COMPILER="${CMAKE_C_COMPILER}")
  endif()
endfunction()
cmake_language(DEFER DIRECTORY ${PROJECT_SOURCE_DIR} CALL posemend_capi_wire_test)
