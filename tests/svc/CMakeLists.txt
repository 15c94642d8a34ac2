# tests/svc: the service mode's command authentication (firmware/src/svc,
# wmr/auth.h) alone, and wmr-cmd (tools/cmd) end to end against a responder
# written independently in Python (docs/service.md).
if(TARGET wmr_auth)
  wmr_add_gtest(test_auth SOURCES test_auth.cpp LIBS wmr_auth LABELS svc)
endif()

# wmr-cmd against tests/svc/responder.py (LCM's Python module from .venv,
# hmac/hashlib of the standard library) over udpm in a private netns.
set(WMR_VENV_PYTHON ${CMAKE_SOURCE_DIR}/.venv/bin/python)
# (native builds: the responder and the netns run on the host)
if(TARGET wmr-cmd AND WMR_LCM_PYTHON_DIR AND EXISTS ${WMR_VENV_PYTHON} AND NOT CMAKE_CROSSCOMPILING)
  add_executable(wmr_svc_make_plan make_plan.c)
  target_link_libraries(wmr_svc_make_plan PRIVATE wmr_io wmr_core m)
  wmr_warnings(wmr_svc_make_plan)
  wmr_add_pytest(svc_wmr_cmd_e2e FILE ${CMAKE_CURRENT_SOURCE_DIR}/test_wmr_cmd_e2e.py
    LABELS "svc;lcm;netns" TIMEOUT 120 PYTHON ${WMR_VENV_PYTHON}
    ARGS --cmd $<TARGET_FILE:wmr-cmd> --types ${WMR_LCM_PYTHON_DIR} --make-plan $<TARGET_FILE:wmr_svc_make_plan>)
  set_tests_properties(svc_wmr_cmd_e2e PROPERTIES RUN_SERIAL ON)
endif()
