# Writes a C++ source that holds a text file's bytes (cmake -P, run by the build whenever the
# file changes; see exporters/CMakeLists.txt):
#   cmake -DINPUT=FILE -DOUTPUT=FILE.cpp -DNAMESPACE=ns -DSYMBOL=kName -DHEADER=dir/x.h -P THIS
# The bytes go in as a hex array (no raw-string delimiter can clash with the text) followed by
# a NUL, and SYMBOL is a `const char* const` to them, declared in HEADER.
foreach(_var INPUT OUTPUT NAMESPACE SYMBOL HEADER)
  if(NOT DEFINED ${_var})
    message(FATAL_ERROR "embed_text.cmake: -D${_var}=... is required")
  endif()
endforeach()
file(READ "${INPUT}" _hex HEX)
string(REGEX MATCHALL "[0-9a-f][0-9a-f]" _bytes "${_hex}")
list(FIND _bytes "00" _nul)
if(NOT _nul EQUAL -1)
  message(FATAL_ERROR "embed_text.cmake: ${INPUT} holds a NUL byte")
endif()
string(REGEX REPLACE "([0-9a-f][0-9a-f])" "0x\\1," _array "${_hex}")
# Sixteen bytes a line (CMake's regular expressions have no {n}).
string(REPEAT "0x..," 16 _line)
string(REGEX REPLACE "(${_line})" "\\1\n    " _array "${_array}")
file(WRITE "${OUTPUT}"
  "// Generated from ${INPUT} by exporters/embed_text.cmake: do not edit.\n"
  "#include \"${HEADER}\"\n\n"
  "namespace ${NAMESPACE} {\n\n"
  "namespace {\n"
  "const unsigned char kBytes[] = {\n    ${_array}0x00};\n"
  "}  // namespace\n\n"
  "const char* const ${SYMBOL} = reinterpret_cast<const char*>(kBytes);\n\n"
  "}  // namespace ${NAMESPACE}\n")
