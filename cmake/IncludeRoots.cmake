# Include roots: each target compiles against its own headers and the public headers of the
# targets it links, nothing else, so that an include against the layering (nn/ or mocap/ reaching
# up, infer/ reaching into train/, the runtime into the tools' side) fails to compile.
#
# The source tree's root is on no include path. Instead each target gets a folder of links in the
# build tree, ${PROJECT_BINARY_DIR}/include/NAME, holding links to its headers under their own
# project-relative names (include/posemend_nn/nn/layers.h -> nn/layers.h), so the spelling
# `#include "nn/layers.h"` stays and compiler messages name a path that opens the real file. The
# public root is the target's PUBLIC include folder, so it is seen by the target and by whatever
# links it; a private root (the .inc files of nn/) by the target alone. nlohmann-json's folder of
# links for cross builds (cmake/Dependencies.cmake) is made the same way.
#
# The links are rebuilt at every configure, and the headers are globbed with CONFIGURE_DEPENDS
# where the folders use this, so adding or removing a header reconfigures (a removed header's link
# is gone, not left dangling). scripts/check_layering.py (the ctest Layering.NoUpwardIncludes)
# checks the rule itself, independently of these folders: it preprocesses every file of core/,
# nn/, mocap/ and infer/ with only the folders that layer may see.

# posemend_link_headers(ROOT_VAR NAME HEADER...): makes ${PROJECT_BINARY_DIR}/include/NAME hold
# links to HEADER... (paths relative to the project's source folder) and sets ROOT_VAR to it.
function(posemend_link_headers root_var name)
  set(root "${PROJECT_BINARY_DIR}/include/${name}")
  file(REMOVE_RECURSE "${root}")
  file(MAKE_DIRECTORY "${root}")
  foreach(header ${ARGN})
    if(IS_ABSOLUTE "${header}" OR NOT EXISTS "${PROJECT_SOURCE_DIR}/${header}")
      message(FATAL_ERROR "posemend_link_headers(${name}): '${header}' is not a file relative to ${PROJECT_SOURCE_DIR}")
    endif()
    get_filename_component(dir "${root}/${header}" DIRECTORY)
    file(MAKE_DIRECTORY "${dir}")
    file(CREATE_LINK "${PROJECT_SOURCE_DIR}/${header}" "${root}/${header}" SYMBOLIC)
  endforeach()
  set(${root_var} "${root}" PARENT_SCOPE)
endfunction()

# posemend_include_root(TARGET VISIBILITY HEADER...): the links of HEADER... in a folder named
# after the target (TARGET.private for PRIVATE) and that folder on the target's include path, only
# in the build tree (nothing of it is installed: libposemend installs its one header itself).
function(posemend_include_root target visibility)
  set(name "${target}")
  if(visibility STREQUAL "PRIVATE")
    set(name "${target}.private")
  endif()
  posemend_link_headers(root "${name}" ${ARGN})
  target_include_directories(${target} ${visibility} "$<BUILD_INTERFACE:${root}>")
endfunction()

# posemend_glob_headers(VAR FOLDER PATTERN...): the files of FOLDER (relative to the project's
# source folder) matching PATTERN... (e.g. *.h), as project-relative paths, re-globbed at build
# time.
function(posemend_glob_headers var folder)
  set(globs "")
  foreach(pattern ${ARGN})
    list(APPEND globs "${PROJECT_SOURCE_DIR}/${folder}/${pattern}")
  endforeach()
  file(GLOB found CONFIGURE_DEPENDS RELATIVE "${PROJECT_SOURCE_DIR}" ${globs})
  list(SORT found)
  set(${var} ${found} PARENT_SCOPE)
endfunction()
