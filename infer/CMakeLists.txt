# infer: model loading, denoising, streaming, the C library. Builds on mocap and nn; never on train.
#
# Two libraries:
#  - posemend_runtime: everything a running denoiser needs, with no HDF5: the Denoiser and
#    StreamDenoiser, the JSON glue, and the deployment artifact (infer/artifact.h) as its model
#    format. libposemend (infer/capi) links this one only.
#  - posemend_infer: the runtime plus the tools' side: the HDF5 model file (model_h5.cpp:
#    save_model, load_model of either format, on core/h5.h), the ONNX export, the viewer's
#    server and where the default model is (default_model.cpp: this build's paths, which an
#    engine's library has no use for). The command-line tool, train/ and the tests link it.
# Each has its own include root (cmake/IncludeRoots.cmake): the tools' headers (onnx_export.h,
# viewer_server.h, default_model.h) are not in the runtime's, so the runtime and libposemend
# cannot include them.
include(GNUInstallDirs)
set(POSEMEND_INFER_HDF5_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/model_h5.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/onnx_export.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/viewer_server.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/default_model.cpp)
file(GLOB POSEMEND_RUNTIME_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM POSEMEND_RUNTIME_SOURCES ${POSEMEND_INFER_HDF5_SOURCES})
set(POSEMEND_INFER_TOOL_HEADERS infer/default_model.h infer/onnx_export.h infer/viewer_server.h)
posemend_glob_headers(POSEMEND_RUNTIME_HEADERS infer *.h)
list(REMOVE_ITEM POSEMEND_RUNTIME_HEADERS ${POSEMEND_INFER_TOOL_HEADERS})

add_library(posemend_runtime STATIC ${POSEMEND_RUNTIME_SOURCES})
posemend_unity(posemend_runtime)
posemend_include_root(posemend_runtime PUBLIC ${POSEMEND_RUNTIME_HEADERS})
target_link_libraries(posemend_runtime PUBLIC posemend_mocap posemend_nn posemend_core_json posemend_json PRIVATE posemend_warnings)
# The git revision header (cmake/Revision.cmake), for model_file.cpp alone.
add_dependencies(posemend_runtime posemend_git_revision)
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/model_file.cpp PROPERTIES INCLUDE_DIRECTORIES ${POSEMEND_GENERATED_DIR})
# The reduced-precision copy's scalar arithmetic in one rounding per operation whatever the
# target: w8a8 rounds its activations by (x * inv + 1.5 * 2^23) - 1.5 * 2^23, which an FMA would
# fuse (infer/half_model.h), so that one rule gives the same integers in every build.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/half_model.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")

if(POSEMEND_RUNTIME_ONLY)
  add_subdirectory(capi)
  add_subdirectory(unity)
  return()
endif()

add_library(posemend_infer STATIC ${POSEMEND_INFER_HDF5_SOURCES})
posemend_unity(posemend_infer)
posemend_include_root(posemend_infer PUBLIC ${POSEMEND_INFER_TOOL_HEADERS})
target_link_libraries(posemend_infer PUBLIC posemend_runtime posemend_core_h5 posemend_hdf5 PRIVATE posemend_warnings)

# The default model (infer/default_model.h): the shipped artifact in the source tree, and where
# `cmake --install` puts it, beside the CLI (cli/CMakeLists.txt installs the tool in BINDIR).
set(POSEMEND_DEFAULT_MODEL ${PROJECT_SOURCE_DIR}/models/live.pmd)
set(POSEMEND_MODEL_INSTALL_DIR ${CMAKE_INSTALL_DATADIR}/posemend)
file(RELATIVE_PATH _posemend_bin_to_models ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_DATADIR}/posemend)
target_compile_definitions(posemend_infer PRIVATE
  POSEMEND_SOURCE_MODEL_DIR="${PROJECT_SOURCE_DIR}/models"
  POSEMEND_INSTALL_MODEL_DIR="${CMAKE_INSTALL_FULL_DATADIR}/posemend"
  POSEMEND_BIN_TO_MODEL_DIR="${_posemend_bin_to_models}")
install(FILES ${POSEMEND_DEFAULT_MODEL} ${PROJECT_SOURCE_DIR}/models/MODEL_CARD.md DESTINATION ${POSEMEND_MODEL_INSTALL_DIR})

add_subdirectory(capi)
add_subdirectory(python)
add_subdirectory(unity)
add_subdirectory(viewer)
