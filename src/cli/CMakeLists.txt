file(GLOB _cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(celwater ${_cli_sources})
target_link_libraries(celwater PRIVATE celwater_pipeline celwater_job celwater_io celwater::core CLI11::CLI11 fmt::fmt
                      celwater::usd_runtime)
target_compile_definitions(celwater PRIVATE CELWATER_VERSION="${PROJECT_VERSION}")
celwater_use_usd_rpath(celwater)
