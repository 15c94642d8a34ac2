# tools/: the C++ tools, each after what it links (the other folders of tools/
# are scripts). json and topp are self-contained; the planner links both, the
# SIL the JSON writer; cmd (wmr-cmd, C) the auth library, io and LCM.
foreach(dir json topp planner sil cmd)
  add_subdirectory(${dir})
endforeach()
