# The Unity package (UPM layout), assembled at install time into
# share/posemend/unity/com.posemend.denoiser: package.json, Runtime/ (this folder's C# plus the C#
# binding infer/Posemend.cs, copied rather than kept twice in git), Samples~/, Documentation~/,
# and Plugins/<platform>/ with the library this build made (Linux x86-64 here; the other
# platforms' folders are where their builds go, see Documentation~/index.md).
include(GNUInstallDirs)
set(POSEMEND_UNITY_PACKAGE ${CMAKE_INSTALL_DATADIR}/posemend/unity/com.posemend.denoiser)
# For the deferred test wiring below, which runs in the top-level directory's scope.
set_property(GLOBAL PROPERTY POSEMEND_UNITY_PACKAGE ${POSEMEND_UNITY_PACKAGE})
install(FILES package.json DESTINATION ${POSEMEND_UNITY_PACKAGE})
install(DIRECTORY Runtime Samples~ Documentation~ DESTINATION ${POSEMEND_UNITY_PACKAGE} PATTERN CMakeLists.txt EXCLUDE)
install(FILES ${PROJECT_SOURCE_DIR}/infer/Posemend.cs DESTINATION ${POSEMEND_UNITY_PACKAGE}/Runtime)
if(CMAKE_SYSTEM_NAME STREQUAL "Linux" AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  # Unity's DllImport("posemend") loads libposemend.so: the real file under the plain name.
  install(FILES $<TARGET_FILE:posemend_shared> DESTINATION ${POSEMEND_UNITY_PACKAGE}/Plugins/Linux/x86_64 RENAME libposemend.so)
endif()

# tests/test_unity.cpp installs the package and compiles its C# with mcs (its executable,
# posemend_tests, is made by tests/CMakeLists.txt, after this folder: wired by a deferred call, as
# infer/capi's is).
function(posemend_unity_wire_test)
  if(TARGET posemend_tests)
    get_property(_package GLOBAL PROPERTY POSEMEND_UNITY_PACKAGE)
    add_dependencies(posemend_tests posemend_shared)
    target_compile_definitions(posemend_tests PRIVATE
      POSEMEND_UNITY_BUILD_DIR="${PROJECT_BINARY_DIR}"
      POSEMEND_UNITY_PACKAGE="${_package}"
      POSEMEND_CMAKE_COMMAND="${CMAKE_COMMAND}")
  endif()
endfunction()
cmake_language(DEFER DIRECTORY ${PROJECT_SOURCE_DIR} CALL posemend_unity_wire_test)
