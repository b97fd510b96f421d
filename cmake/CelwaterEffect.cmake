# celwater_add_effect(NAME SOURCES src... [SCHEMA file.json] [LIBS lib...] [VERSION x.y.z])
# Builds an effect plugin: a shared module `NAME.so` in the plugin folder of the build tree (and
# the install), linked against celwater::core. With SCHEMA, the file's text is compiled in as
# `extern const char* const celwater_schema_NAME`. VERSION (default: the calling project's
# PROJECT_VERSION) is what the effect reports as its version (EffectModule::version). Installed with find_package(celwater), so a
# studio builds its own effects outside this tree with the same one call.
function(celwater_add_effect name)
  cmake_parse_arguments(ARG "" "SCHEMA;VERSION" "SOURCES;LIBS" ${ARGN})
  if(NOT ARG_VERSION)
    set(ARG_VERSION "${PROJECT_VERSION}")
  endif()
  set(_sources ${ARG_SOURCES})
  if(ARG_SCHEMA)
    celwater_embed_text(_schema_cpp "celwater_schema_${name}" "${ARG_SCHEMA}")
    list(APPEND _sources "${_schema_cpp}")
  endif()
  add_library(celwater_effect_${name} MODULE ${_sources})
  target_link_libraries(celwater_effect_${name} PRIVATE celwater::core ${ARG_LIBS})
  target_compile_definitions(celwater_effect_${name} PRIVATE CELWATER_EFFECT_VERSION="${ARG_VERSION}")
  if(NOT DEFINED CELWATER_PLUGIN_SUBDIR)
    set(CELWATER_PLUGIN_SUBDIR lib/celwater/plugins)
  endif()
  set_target_properties(celwater_effect_${name} PROPERTIES
    OUTPUT_NAME "${name}" PREFIX ""
    LIBRARY_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/${CELWATER_PLUGIN_SUBDIR}"
    CXX_VISIBILITY_PRESET hidden
    BUILD_RPATH "$<TARGET_FILE_DIR:celwater::core>"
    INSTALL_RPATH "$ORIGIN/../..")
  if(NOT CELWATER_EFFECT_NO_INSTALL)
    install(TARGETS celwater_effect_${name} LIBRARY DESTINATION ${CELWATER_PLUGIN_SUBDIR})
  endif()
endfunction()
