# core: the base every other folder builds on. Three small libraries, so that each layer takes
# only the dependencies it needs (mocap/ and nn/ stay on Eigen and OpenMP):
#  - posemend_core: errors (InputError, the one check macro POSEMEND_CHECK and its CheckError),
#    text scanning and formatting, atomic files, the one spelling of each settings enum
#    (EnumNames), the batch commands' allocator policy. The standard library only.
#  - posemend_core_json: the JSON config reader (ConfigNode, parse_json_text). nlohmann-json.
#  - posemend_core_h5: HDF5 access (h5::File). HDF5; not in the runtime (libposemend opens
#    deployment artifacts and links no HDF5), so not built with POSEMEND_RUNTIME_ONLY.
# Each has its own include root (cmake/IncludeRoots.cmake) holding its headers only.
add_library(posemend_core STATIC ${CMAKE_CURRENT_SOURCE_DIR}/error.cpp ${CMAKE_CURRENT_SOURCE_DIR}/text.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/allocator.cpp)
posemend_unity(posemend_core)
posemend_include_root(posemend_core PUBLIC core/allocator.h core/enum_names.h core/error.h core/text.h)
target_link_libraries(posemend_core PUBLIC posemend_codegen PRIVATE posemend_warnings)

add_library(posemend_core_json STATIC ${CMAKE_CURRENT_SOURCE_DIR}/json_config.cpp)
posemend_include_root(posemend_core_json PUBLIC core/json_config.h)
target_link_libraries(posemend_core_json PUBLIC posemend_core posemend_json PRIVATE posemend_warnings)

if(NOT POSEMEND_RUNTIME_ONLY)
  add_library(posemend_core_h5 STATIC ${CMAKE_CURRENT_SOURCE_DIR}/h5.cpp)
  posemend_include_root(posemend_core_h5 PUBLIC core/h5.h)
  target_link_libraries(posemend_core_h5 PUBLIC posemend_core posemend_hdf5 PRIVATE posemend_warnings)
endif()
