# The Python module celwater._celwater (`pip install .`, scikit-build-core): the same static
# libraries the command links, bound with pybind11. It links no libpython (the interpreter's own
# Py* symbols serve it and the libPxr* libraries) and exports only its init function: the
# libraries inside it are hidden (--exclude-libs), so nothing of celwater's can interpose on a
# host's symbols (Blender's) or be interposed on.
find_package(Python 3.11 REQUIRED COMPONENTS Interpreter Development.Module)
if(NOT pybind11_DIR)
  execute_process(COMMAND "${Python_EXECUTABLE}" -m pybind11 --cmakedir OUTPUT_VARIABLE _pybind11_dir
                  OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE _pybind11_found)
  if(_pybind11_found EQUAL 0)
    set(pybind11_DIR "${_pybind11_dir}")
  endif()
endif()
find_package(pybind11 CONFIG REQUIRED)

file(GLOB _python_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
pybind11_add_module(celwater_python MODULE ${_python_sources})
set_target_properties(celwater_python PROPERTIES OUTPUT_NAME _celwater
  LIBRARY_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/python/celwater")
target_include_directories(celwater_python PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(celwater_python PRIVATE celwater_pipeline celwater_job celwater_io celwater::core)
target_link_options(celwater_python PRIVATE -Wl,--exclude-libs,ALL)
celwater_use_usd_rpath(celwater_python FROM .)
install(TARGETS celwater_python LIBRARY DESTINATION . COMPONENT python)

# One TBB: Debian's libopenvdb asks for libtbb.so.12, OpenUSD's for pxr-tbb's libtbb.so. The
# command's installation answers with a symlink (CelwaterInstall); a wheel cannot hold one, so the
# package has a library named libtbb.so.12 with no code that needs libtbb.so: TBB's symbols
# (unversioned) resolve to pxr-tbb's, and a host loaded after celwater asking for libtbb.so.12
# gets the same runtime rather than a second one.
if(CELWATER_WHEEL)
  add_library(celwater_tbb_forward SHARED tbb_forward.c)
  target_link_libraries(celwater_tbb_forward PRIVATE TBB::tbb)
  target_link_options(celwater_tbb_forward PRIVATE -Wl,--no-as-needed -Wl,-soname,libtbb.so.12)
  set_target_properties(celwater_tbb_forward PROPERTIES OUTPUT_NAME tbb PREFIX lib SUFFIX .so.12
    LIBRARY_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/wheel/tbb" INSTALL_RPATH "$ORIGIN/../../../../TBB/lib")
  install(TARGETS celwater_tbb_forward LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/celwater/tbb COMPONENT python)
endif()
