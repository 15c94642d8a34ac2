# tools/: the C++ tools, each after what it links (the other folders of tools/
# are scripts). json and topp are self-contained; the planner links both, the
# SIL the JSON writer; cmd (wmr-cmd, C) the auth library, io and LCM.
# The robot's cross-build (WMR_FIRMWARE_ONLY) has no simulator, so no SIL.
set(_wmr_tool_dirs json topp planner sil cmd)
if(WMR_FIRMWARE_ONLY)
  list(REMOVE_ITEM _wmr_tool_dirs sil)
endif()
foreach(dir ${_wmr_tool_dirs})
  add_subdirectory(${dir})
endforeach()
