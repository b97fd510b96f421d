# celwater_embed_text(OUT_CPP SYMBOL FILE): generates a .cpp defining
# `extern const char* const SYMBOL` with the text of FILE, so schemas ship inside the binaries
# (one source of truth, no run-time file look-up). Regenerated when FILE changes.
function(celwater_embed_text out_var symbol file)
  get_filename_component(_abs "${file}" ABSOLUTE)
  set(_out "${CMAKE_CURRENT_BINARY_DIR}/embed_${symbol}.cpp")
  file(READ "${_abs}" _text)
  set(_content "// generated from ${file}: do not edit\nextern const char* const ${symbol};\nconst char* const ${symbol} = R\"celwater_embed(${_text})celwater_embed\";\n")
  file(GENERATE OUTPUT "${_out}" CONTENT "${_content}")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${_abs}")
  set(${out_var} "${_out}" PARENT_SCOPE)
endfunction()
