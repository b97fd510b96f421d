# The wake effect: a ship's foamy wake on the FFT ocean (src/core/wake does the computation).
celwater_add_effect(wake SOURCES wake.cpp
                    SCHEMA ${PROJECT_SOURCE_DIR}/schemas/effects/wake.schema.json)
