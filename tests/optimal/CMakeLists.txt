# The time-optimal mode on board: in the in-process SIL (wmr-sil),
# asserted from its JSON (tests/optimal/test_optimal_sil.py). Needs wmr-sil and
# wmr-plan; where either target is missing the tests still exist and fail.
set(_opt_sil "")
set(_opt_plan "")
if(TARGET wmr-sil)
  set(_opt_sil $<TARGET_FILE:wmr-sil>)
endif()
if(TARGET wmr-plan)
  set(_opt_plan $<TARGET_FILE:wmr-plan>)
endif()
foreach(case acceptance heavy margin)
  wmr_add_pytest(optimal_sil_${case} FILE ${CMAKE_CURRENT_SOURCE_DIR}/test_optimal_sil.py::test_${case}
                 LABELS "sil;optimal" TIMEOUT 600
                 ARGS "--sil=${_opt_sil}" "--plan-tool=${_opt_plan}"
                      --config-dir ${WMR_CONFIG_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/optimal_${case})
endforeach()
