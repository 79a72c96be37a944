# The Python binding (infer/python/posemend: ctypes over libposemend, no compiled extension, so
# nothing to build per Python version). `cmake --install` puts the package in Debian's folder for
# Python 3 modules that are not tied to one interpreter version, <prefix>/lib/python3/dist-packages
# (POSEMEND_PYTHON_INSTALL_DIR; with the prefix /usr that is where python3 looks already,
# elsewhere give PYTHONPATH=<prefix>/lib/python3/dist-packages), and beside it
# _install_location.py, which tells the package where the library went (relative to the
# package, so the install folder can be moved as a whole).
include(GNUInstallDirs)
set(POSEMEND_PYTHON_INSTALL_DIR "lib/python3/dist-packages" CACHE STRING
  "Where cmake --install puts the posemend Python package (relative to the prefix, or absolute)")
set(_package_dir "${POSEMEND_PYTHON_INSTALL_DIR}/posemend")
if(IS_ABSOLUTE "${_package_dir}" OR IS_ABSOLUTE "${CMAKE_INSTALL_LIBDIR}")
  set(_library_dir "${CMAKE_INSTALL_FULL_LIBDIR}")
else()
  # Both below the prefix: the path from one to the other, whatever prefix --install is given.
  file(RELATIVE_PATH _library_dir "/prefix/${_package_dir}" "/prefix/${CMAKE_INSTALL_LIBDIR}")
endif()
set(_location "${CMAKE_CURRENT_BINARY_DIR}/_install_location.py")
file(WRITE "${_location}" "# Written by infer/python/CMakeLists.txt for the installed package: the folder of\n"
  "# libposemend, relative to this package's folder (or absolute).\nLIBRARY_DIR = \"${_library_dir}\"\n")
install(DIRECTORY posemend DESTINATION "${POSEMEND_PYTHON_INSTALL_DIR}" FILES_MATCHING PATTERN "*.py" PATTERN "__pycache__" EXCLUDE)
install(FILES "${_location}" DESTINATION "${_package_dir}")
