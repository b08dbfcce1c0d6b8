# one static library per layer; the layer table in DESIGN.md says who may link whom
function(kf_layer name)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${name}/*.c)
  if(srcs)
    add_library(kf_${name} STATIC ${srcs})
    target_include_directories(kf_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(kf_${name} PUBLIC ${ARGN})
  else()
    add_library(kf_${name} INTERFACE)
    target_include_directories(kf_${name} INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(kf_${name} INTERFACE ${ARGN})
  endif()
endfunction()

# a definition the layer's own sources and its users both see
function(kf_define target def)
  get_target_property(type ${target} TYPE)
  if(type STREQUAL "INTERFACE_LIBRARY")
    target_compile_definitions(${target} INTERFACE ${def})
  else()
    target_compile_definitions(${target} PUBLIC ${def})
  endif()
endfunction()

kf_layer(base m)
kf_layer(sym kf_base)
kf_layer(model kf_sym LibXml2::LibXml2)
kf_layer(mb kf_model)
# the runtime's interface headers (templates/kf_model.h, kf_runtime_info.h), which the
# emitters write to, as a target rather than a relative path into templates/
add_library(kf_runtime_headers INTERFACE)
target_include_directories(kf_runtime_headers INTERFACE ${KANEFMU_SOURCE_DIR}/templates)
kf_layer(emit kf_mb LibXml2::LibXml2 kf_runtime_headers)
kf_layer(fmu kf_emit PkgConfig::MINIZIP ZLIB::ZLIB)
# the build tree mirrors the installed layout (<exe>/../share/kanefmu), so the tool finds the
# runtime by one rule and carries no path of the sources
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/share/kanefmu)
foreach(d templates fmi_headers)
  file(CREATE_LINK ${KANEFMU_SOURCE_DIR}/${d} ${CMAKE_BINARY_DIR}/share/kanefmu/${d} SYMBOLIC)
endforeach()

file(GLOB cli_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.c)
add_executable(kanefmu ${cli_srcs})
target_link_libraries(kanefmu PRIVATE kf_fmu)
target_compile_definitions(kanefmu PRIVATE KANEFMU_VERSION="${PROJECT_VERSION}")

# the Python drivers of `kanefmu chart` and `kanefmu simplify` and their C master, copied to where
# the command looks for them (<exe>/../share/kanefmu/tools): the same place in the build tree as
# in an installed prefix, so neither reads the source tree at run time
file(GLOB kf_tool_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/tools/*.py
     ${CMAKE_CURRENT_SOURCE_DIR}/cli/tools/*.c)
set(kf_tools_dir ${CMAKE_CURRENT_BINARY_DIR}/../share/kanefmu/tools)
add_custom_target(kanefmu_tools ALL
                  COMMAND ${CMAKE_COMMAND} -E make_directory ${kf_tools_dir}
                  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${kf_tool_files} ${kf_tools_dir}
                  DEPENDS ${kf_tool_files} VERBATIM)
