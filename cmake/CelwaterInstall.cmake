# cmake --install: the binary, the plugins, the interface headers (and core headers for effects
# that reuse Voronoi, splines, the rasteriser), and a CMake package for find_package(celwater).
# The Python package (CELWATER_WHEEL) holds what runs only: the binary, the libraries, the
# plugins and the USD resources below site-packages/celwater, and the module.
include(CMakePackageConfigHelpers)
install(TARGETS celwater_core EXPORT celwaterTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} ${CMAKE_INSTALL_INCLUDEDIR}/celwater)
if(NOT CELWATER_WHEEL)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/celwater DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/src/core DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/celwater
          FILES_MATCHING PATTERN "*.h")
  install(EXPORT celwaterTargets NAMESPACE celwater:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/celwater)
  configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/celwaterConfig.cmake.in
    ${PROJECT_BINARY_DIR}/celwaterConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/celwater)
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/celwaterConfigVersion.cmake
    COMPATIBILITY SameMinorVersion)
  install(FILES ${PROJECT_BINARY_DIR}/celwaterConfig.cmake ${PROJECT_BINARY_DIR}/celwaterConfigVersion.cmake
          ${PROJECT_SOURCE_DIR}/cmake/CelwaterEffect.cmake ${PROJECT_SOURCE_DIR}/cmake/CelwaterEmbed.cmake
          DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/celwater)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/schemas DESTINATION ${CMAKE_INSTALL_DATADIR}/celwater)
endif()
if(CELWATER_BUILD_CLI)
  install(TARGETS celwater RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(DIRECTORY ${CELWATER_USD_PLUGINFO_DIR} DESTINATION ${CMAKE_INSTALL_DATADIR}/celwater)
  if(NOT CELWATER_WHEEL)
    # A symlink, not a copy: a copy would be a second TBB runtime in the process. (A wheel holds
    # no symlinks: the Python package has a forwarding library instead, src/python.)
    install(CODE "file(MAKE_DIRECTORY \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_LIBDIR}/celwater/tbb\")
      file(CREATE_LINK \"${CELWATER_SITE_PACKAGES}/TBB/lib/libtbb.so\"
           \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_LIBDIR}/celwater/tbb/libtbb.so.12\" SYMBOLIC)")
  endif()
endif()
