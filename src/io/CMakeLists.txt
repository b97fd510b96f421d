# celwater_io: the writers (USD through Sdf, EXR and PNG through OIIO, VDB, OCIO colour, manifest).
# Writers never compute effect content.
file(GLOB_RECURSE _io_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(celwater_io STATIC ${_io_sources})
target_include_directories(celwater_io PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(celwater_io PUBLIC celwater::core fmt::fmt
  PRIVATE OpenImageIO::OpenImageIO OpenEXR::OpenEXR Imath::Imath OpenColorIO::OpenColorIO
          OpenVDB::openvdb celwater::usd_runtime PkgConfig::XXHASH)
target_compile_definitions(celwater_io PRIVATE
  CELWATER_PLUGINFO_SUBDIR="${CMAKE_INSTALL_DATADIR}/celwater/usd-plugins")
