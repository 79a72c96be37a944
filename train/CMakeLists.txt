# train: the prepared dataset, training, cross-validation, sweeps. Builds on core, mocap, nn and
# infer (its include root, cmake/IncludeRoots.cmake, holds train's headers only).
file(GLOB POSEMEND_TRAIN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(POSEMEND_TRAIN_SOURCES)
  posemend_glob_headers(POSEMEND_TRAIN_HEADERS train *.h)
  add_library(posemend_train STATIC ${POSEMEND_TRAIN_SOURCES})
  posemend_unity(posemend_train)
  posemend_include_root(posemend_train PUBLIC ${POSEMEND_TRAIN_HEADERS})
  target_link_libraries(posemend_train PUBLIC posemend_mocap posemend_nn posemend_infer posemend_core_h5 posemend_core_json posemend_hdf5 posemend_json posemend_openmp PRIVATE posemend_warnings)
  # MPI is seen by train/mpi_comm.cpp alone (the rest of train/ calls its small interface).
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/mpi_comm.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
  if(POSEMEND_HAVE_MPI)
    # Its headers as SYSTEM (our warnings are about our code), its libraries linked.
    get_target_property(_mpi_inc MPI::MPI_C INTERFACE_INCLUDE_DIRECTORIES)
    target_include_directories(posemend_train SYSTEM PRIVATE ${_mpi_inc})
    set_property(SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/mpi_comm.cpp APPEND PROPERTY COMPILE_DEFINITIONS POSEMEND_HAVE_MPI=1)
    target_link_libraries(posemend_train PRIVATE ${MPI_C_LIBRARIES})
  endif()
else()
  add_library(posemend_train INTERFACE)
  target_link_libraries(posemend_train INTERFACE posemend_mocap posemend_nn posemend_infer)
endif()
