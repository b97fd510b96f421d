celwater_add_effect(caustics SOURCES caustics.cpp
                    SCHEMA ${PROJECT_SOURCE_DIR}/schemas/effects/caustics.schema.json)
