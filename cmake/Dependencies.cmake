# Every dependency comes from Debian's packages (scripts/setup.sh installs them).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
if(NOT POSEMEND_RUNTIME_ONLY)
  find_package(HDF5 REQUIRED COMPONENTS C)
endif()
find_package(Threads REQUIRED)
# OpenMPI (Debian's openmpi-bin libopenmpi-dev) for `sweep --runner mpi` and data-parallel
# `train --runner mpi` (train/mpi_comm.cpp): AUTO uses it when found, ON requires it, OFF builds
# without (then --runner mpi is refused with a message).
set(POSEMEND_MPI AUTO CACHE STRING "MPI for --runner mpi: AUTO, ON or OFF")
set_property(CACHE POSEMEND_MPI PROPERTY STRINGS AUTO ON OFF)
if(NOT POSEMEND_MPI MATCHES "^(AUTO|ON|OFF)$")
  message(FATAL_ERROR "POSEMEND_MPI=${POSEMEND_MPI}: expected AUTO, ON or OFF")
endif()
set(POSEMEND_HAVE_MPI OFF)
if(NOT POSEMEND_RUNTIME_ONLY AND NOT POSEMEND_MPI STREQUAL "OFF")
  if(POSEMEND_MPI STREQUAL "ON")
    find_package(MPI REQUIRED COMPONENTS C)
  else()
    find_package(MPI QUIET COMPONENTS C)
  endif()
  if(MPI_C_FOUND)
    set(POSEMEND_HAVE_MPI ON)
  endif()
endif()
message(STATUS "posemend: MPI runner ${POSEMEND_HAVE_MPI}")
# OpenMP is for the offline code's own loops only (train/prepare.cpp; the tests and benchmarks get
# it through posemend_train): the runtime libraries (nn, mocap, infer) compile without it, so
# libposemend needs no OpenMP library (tests/test_capi.cpp checks its dynamic section). nn has its
# own threads and thread count (nn/threads.h). A runtime-only build (the cross builds) has no
# offline code and so never looks for OpenMP.
if(POSEMEND_OPENMP AND NOT POSEMEND_RUNTIME_ONLY)
  find_package(OpenMP REQUIRED COMPONENTS CXX)
endif()

# Dependencies' headers are SYSTEM so that our warnings stay about our code.
add_library(posemend_eigen INTERFACE)
target_link_libraries(posemend_eigen INTERFACE Eigen3::Eigen)
get_target_property(_eigen_inc Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
target_include_directories(posemend_eigen SYSTEM INTERFACE ${_eigen_inc})
# Eigen never threads its products (with -fopenmp it would, through OpenMP): nn splits the large
# ones over its own threads (nn/gemm.cpp). Everywhere, so that Eigen's inline code is the same in
# the runtime's objects (no -fopenmp) and in those of train/, the tests and the CLI (-fopenmp).
target_compile_definitions(posemend_eigen INTERFACE EIGEN_DONT_PARALLELIZE)

# nlohmann-json through a target of ours: a cross build must not see the host's /usr/include (its
# package's include folder), only the one library's headers, through a folder of links.
add_library(posemend_json INTERFACE)
if(CMAKE_CROSSCOMPILING)
  get_target_property(_json_inc nlohmann_json::nlohmann_json INTERFACE_INCLUDE_DIRECTORIES)
  find_path(_json_header nlohmann/json.hpp PATHS ${_json_inc} NO_DEFAULT_PATH NO_CMAKE_FIND_ROOT_PATH REQUIRED)
  set(_json_links "${PROJECT_BINARY_DIR}/third_party/include")
  file(MAKE_DIRECTORY "${_json_links}")
  file(CREATE_LINK "${_json_header}/nlohmann" "${_json_links}/nlohmann" SYMBOLIC)
  target_include_directories(posemend_json SYSTEM INTERFACE "${_json_links}")
else()
  target_link_libraries(posemend_json INTERFACE nlohmann_json::nlohmann_json)
endif()

if(NOT POSEMEND_RUNTIME_ONLY)
  add_library(posemend_hdf5 INTERFACE)
  target_include_directories(posemend_hdf5 SYSTEM INTERFACE ${HDF5_C_INCLUDE_DIRS} ${HDF5_INCLUDE_DIRS})
  target_link_libraries(posemend_hdf5 INTERFACE ${HDF5_C_LIBRARIES})
  target_compile_definitions(posemend_hdf5 INTERFACE ${HDF5_C_DEFINITIONS} H5_USE_110_API)
endif()

add_library(posemend_openmp INTERFACE)
if(POSEMEND_OPENMP AND NOT POSEMEND_RUNTIME_ONLY)
  target_link_libraries(posemend_openmp INTERFACE OpenMP::OpenMP_CXX)
endif()
