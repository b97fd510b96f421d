# celwater_io: the writers (USD through Sdf, EXR through OpenEXR, PNG through libpng, VDB, OCIO
# colour, manifest). Writers never compute effect content.
# OpenImageIO is linked only by the image reader module (image/oiio_module), loaded at run time.
find_package(PNG REQUIRED)
file(GLOB_RECURSE _io_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER _io_sources EXCLUDE REGEX "/oiio_module/")
set(CELWATER_MODULE_SUBDIR ${CMAKE_INSTALL_LIBDIR}/celwater)
add_library(celwater_io STATIC ${_io_sources})
target_include_directories(celwater_io PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(celwater_io PUBLIC celwater::core fmt::fmt
  PRIVATE OpenEXR::OpenEXR Imath::Imath PNG::PNG OpenColorIO::OpenColorIO
          OpenVDB::openvdb celwater::usd PkgConfig::XXHASH ${CMAKE_DL_LIBS})
# The installation's folders, relative to the library folder that holds libcelwater_core.so
# (io/install): the same below the build tree, an installed prefix and the Python package.
file(RELATIVE_PATH _lib_to_plugins /${CMAKE_INSTALL_LIBDIR} /${CELWATER_PLUGIN_SUBDIR})
file(RELATIVE_PATH _lib_to_modules /${CMAKE_INSTALL_LIBDIR} /${CELWATER_MODULE_SUBDIR})
file(RELATIVE_PATH _lib_to_pluginfo /${CMAKE_INSTALL_LIBDIR} /${CMAKE_INSTALL_DATADIR}/celwater/usd-plugins)
file(RELATIVE_PATH _lib_to_bin /${CMAKE_INSTALL_LIBDIR} /${CMAKE_INSTALL_BINDIR})
target_compile_definitions(celwater_io PRIVATE
  CELWATER_CORE_SONAME="$<TARGET_SONAME_FILE_NAME:celwater_core>"
  CELWATER_LIB_TO_PLUGINS="${_lib_to_plugins}" CELWATER_LIB_TO_MODULES="${_lib_to_modules}"
  CELWATER_LIB_TO_PLUGINFO="${_lib_to_pluginfo}" CELWATER_LIB_TO_BIN="${_lib_to_bin}")

add_library(celwater_image_input MODULE image/oiio_module/read_image_oiio.cpp)
target_include_directories(celwater_image_input PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(celwater_image_input PRIVATE celwater::core fmt::fmt OpenImageIO::OpenImageIO)
set_target_properties(celwater_image_input PROPERTIES
  PREFIX "" CXX_VISIBILITY_PRESET hidden
  LIBRARY_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/${CELWATER_MODULE_SUBDIR}"
  BUILD_RPATH "$<TARGET_FILE_DIR:celwater::core>"
  INSTALL_RPATH "$ORIGIN/..")
install(TARGETS celwater_image_input LIBRARY DESTINATION ${CELWATER_MODULE_SUBDIR})
# The binary loads the module by name at run time: build it with the binary.
add_dependencies(celwater_io celwater_image_input)
