# tools/: the C++ tools, each after what it links (the other folders of tools/
# are scripts). json and topp are self-contained; the planner links both, the
# SIL the JSON writer.
foreach(dir json topp planner sil)
  add_subdirectory(${dir})
endforeach()
