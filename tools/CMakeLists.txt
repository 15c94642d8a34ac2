# tools/: offline planner, SIL harness, report and log tools. Each subfolder
# with a CMakeLists.txt is built.
file(GLOB WMR_TOOL_DIRS LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir ${WMR_TOOL_DIRS})
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
