# Plant simulator tests (sim/).
wmr_add_gtest(test_plant SOURCES test_plant.cpp LIBS wmr_plant wmr_io LABELS sim)
target_compile_definitions(test_plant PRIVATE WMR_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../..")
wmr_add_gtest(test_contact SOURCES test_contact.cpp LIBS wmr_plant LABELS sim)

# SIL acceptance: wmr-sil on scenarios 1 and 2, the torque-bound
# variant and determinism, asserted from its JSON (tests/sim/test_sil.py).
if(TARGET wmr-sil)
  set(_wmr_plan_tool "")
  if(TARGET wmr-plan)
    set(_wmr_plan_tool $<TARGET_FILE:wmr-plan>)
  endif()
  set(_sil_plans ${CMAKE_CURRENT_BINARY_DIR}/sil_plans)
  foreach(case plans scenarios torque_bound determinism agreement)
    wmr_add_pytest(sil_${case} FILE ${CMAKE_CURRENT_SOURCE_DIR}/test_sil.py::test_${case} LABELS "sil;sim" TIMEOUT 900
                   ARGS --sil $<TARGET_FILE:wmr-sil> "--plan-tool=${_wmr_plan_tool}"
                        --config-dir ${WMR_CONFIG_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/sil_${case}
                        --plan-dir ${_sil_plans})
    if(case STREQUAL "plans")
      # planning once for all cases (fixture); fresh plans on every ctest run
      set_tests_properties(sil_plans PROPERTIES FIXTURES_SETUP wmr_sil_plans)
    else()
      set_tests_properties(sil_${case} PROPERTIES FIXTURES_REQUIRED wmr_sil_plans)
    endif()
  endforeach()
  # the robustness campaign (tools/sil/campaign): a small seeded campaign and its helpers
  wmr_add_pytest(sil_campaign FILE ${CMAKE_CURRENT_SOURCE_DIR}/test_campaign.py LABELS "sil;sim" TIMEOUT 600
                 ARGS --sil $<TARGET_FILE:wmr-sil> "--plan-tool=${_wmr_plan_tool}" --config-dir ${WMR_CONFIG_DIR}
                      --work ${CMAKE_CURRENT_BINARY_DIR}/sil_campaign)
endif()
