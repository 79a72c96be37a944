# Every dependency comes from Debian's packages (scripts/setup.sh installs them).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(Threads REQUIRED)
if(POSEMEND_OPENMP)
  find_package(OpenMP REQUIRED COMPONENTS CXX)
endif()

# Dependencies' headers are SYSTEM so that our warnings stay about our code.
add_library(posemend_eigen INTERFACE)
target_link_libraries(posemend_eigen INTERFACE Eigen3::Eigen)
get_target_property(_eigen_inc Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
target_include_directories(posemend_eigen SYSTEM INTERFACE ${_eigen_inc})

add_library(posemend_hdf5 INTERFACE)
target_include_directories(posemend_hdf5 SYSTEM INTERFACE ${HDF5_C_INCLUDE_DIRS} ${HDF5_INCLUDE_DIRS})
target_link_libraries(posemend_hdf5 INTERFACE ${HDF5_C_LIBRARIES})
target_compile_definitions(posemend_hdf5 INTERFACE ${HDF5_C_DEFINITIONS} H5_USE_110_API)

add_library(posemend_openmp INTERFACE)
if(POSEMEND_OPENMP)
  target_link_libraries(posemend_openmp INTERFACE OpenMP::OpenMP_CXX)
endif()
