# celwater_core: pure computation, no file I/O, no environment. Shared, so that the binary and
# every effect module use one copy. CGAL code sits in its own object library because CGAL adds
# -frounding-math to whatever links it.
file(GLOB_RECURSE _core_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER _core_sources EXCLUDE REGEX "/voronoi/")
file(GLOB_RECURSE _cgal_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/voronoi/*.cpp)

add_library(celwater_core SHARED ${_core_sources})
add_library(celwater::core ALIAS celwater_core)
set_target_properties(celwater_core PROPERTIES EXPORT_NAME core OUTPUT_NAME celwater_core)
target_include_directories(celwater_core PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/celwater>)
target_link_libraries(celwater_core PUBLIC glm::glm nlohmann_json::nlohmann_json TBB::tbb
                      PRIVATE PkgConfig::FFTW3F)

if(_cgal_sources)
  add_library(celwater_voronoi OBJECT ${_cgal_sources})
  target_include_directories(celwater_voronoi PRIVATE ${PROJECT_SOURCE_DIR}/include ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(celwater_voronoi PRIVATE CGAL::CGAL glm::glm TBB::tbb)
  target_sources(celwater_core PRIVATE $<TARGET_OBJECTS:celwater_voronoi>)
endif()
