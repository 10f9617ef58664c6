# The DDS types are generated from amb_types.idl by fastddsgen at build time; the generated code is not
# committed. It gets its own target so our warning flags do not apply to it.
set(_gen ${CMAKE_CURRENT_BINARY_DIR}/gen/amb/idl)
set(_outs ${_gen}/amb_types.h ${_gen}/amb_types.cxx ${_gen}/amb_typesPubSubTypes.h ${_gen}/amb_typesPubSubTypes.cxx)
add_custom_command(
  OUTPUT ${_outs}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_gen}
  COMMAND ${FASTDDSGEN} -replace -d ${_gen} ${CMAKE_CURRENT_SOURCE_DIR}/amb_types.idl > ${_gen}/fastddsgen.log
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/amb_types.idl
  COMMENT "fastddsgen amb_types.idl")
add_library(amb_idl STATIC ${_outs})
target_include_directories(amb_idl PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/gen)
target_compile_options(amb_idl PRIVATE -w)
target_link_libraries(amb_idl PUBLIC fastcdr fastrtps)
