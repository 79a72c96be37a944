# infer: model loading, denoising, streaming, the C library. Builds on mocap and nn; never on train.
#
# Two libraries:
#  - posemend_runtime: everything a running denoiser needs, with no HDF5: the Denoiser and
#    StreamDenoiser, the JSON glue, and the deployment artifact (infer/artifact.h) as its model
#    format. libposemend (infer/capi) links this one only.
#  - posemend_infer: the runtime plus the tools' side: the HDF5 model file (h5.cpp,
#    model_h5.cpp: save_model, load_model of either format), the ONNX export and the viewer's
#    server. The command-line tool, train/ and the tests link it.
set(POSEMEND_INFER_HDF5_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/h5.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/model_h5.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/onnx_export.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/viewer_server.cpp)
file(GLOB POSEMEND_RUNTIME_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM POSEMEND_RUNTIME_SOURCES ${POSEMEND_INFER_HDF5_SOURCES})

add_library(posemend_runtime STATIC ${POSEMEND_RUNTIME_SOURCES})
posemend_unity(posemend_runtime)
target_include_directories(posemend_runtime PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(posemend_runtime PUBLIC posemend_mocap posemend_nn nlohmann_json::nlohmann_json PRIVATE posemend_warnings)
# The git revision header (cmake/Revision.cmake), for model_file.cpp alone.
add_dependencies(posemend_runtime posemend_git_revision)
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/model_file.cpp PROPERTIES INCLUDE_DIRECTORIES ${POSEMEND_GENERATED_DIR})

add_library(posemend_infer STATIC ${POSEMEND_INFER_HDF5_SOURCES})
posemend_unity(posemend_infer)
target_link_libraries(posemend_infer PUBLIC posemend_runtime posemend_hdf5 PRIVATE posemend_warnings)

add_subdirectory(capi)
add_subdirectory(python)
add_subdirectory(unity)
add_subdirectory(viewer)
