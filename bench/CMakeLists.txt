# celwater_bench: Google Benchmark timings of the effect plugins, loaded the way the CLI loads
# them (job file, overrides, params schema, plugin search path), without any file output.
# `bash bench/run.sh` builds and runs it together with the whole-process and Blender figures.
if(NOT TARGET celwater_job)
  message(STATUS "bench: celwater_job is not built (CELWATER_BUILD_CLI=OFF): no celwater_bench")
  return()
endif()

add_executable(celwater_bench bench_effects.cpp)
target_link_libraries(celwater_bench PRIVATE celwater_job celwater_io celwater::core celwater::usd_runtime
                      benchmark::benchmark TBB::tbb)
# The example jobs are found here unless --jobs-dir says otherwise.
target_compile_definitions(celwater_bench PRIVATE
  CELWATER_BENCH_EXAMPLES_DIR="${PROJECT_SOURCE_DIR}/examples")
# Not installed: the binary must sit in <build>/bin so that the plugin search path finds
# <build>/lib/celwater/plugins (the default runtime output directory gives that).
celwater_use_usd_rpath(celwater_bench)
