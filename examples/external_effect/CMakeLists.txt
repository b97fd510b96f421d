# A studio's own effect, built outside the celwater tree against an installed celwater:
#   cmake -S examples/external_effect -B build-ripple -DCMAKE_PREFIX_PATH=<celwater prefix>
#   cmake --build build-ripple
#   CELWATER_PLUGIN_PATH=build-ripple/lib/celwater/plugins celwater render examples/external_effect/ripple.json
cmake_minimum_required(VERSION 3.22)
project(ripple_effect LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(celwater 0.1 CONFIG REQUIRED)
celwater_add_effect(ripple SOURCES ripple.cpp SCHEMA ${CMAKE_CURRENT_SOURCE_DIR}/ripple.schema.json)
