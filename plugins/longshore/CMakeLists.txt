celwater_add_effect(longshore SOURCES longshore.cpp
                    SCHEMA ${PROJECT_SOURCE_DIR}/schemas/effects/longshore.schema.json)
