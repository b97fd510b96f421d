# The ocean effect: FFT random-wave water (src/core/ocean does the computation).
celwater_add_effect(ocean SOURCES ocean.cpp
                    SCHEMA ${PROJECT_SOURCE_DIR}/schemas/effects/ocean.schema.json)
