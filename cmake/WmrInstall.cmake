# cmake --install layout and the Debian package (CPack DEB) of the robot
# computer: docs/deploy.md lists every installed file and why it is there.
#
#   /usr/bin/wmr-controller, /usr/bin/wmr-plan       the controller, the planner
#   /usr/bin/wmr-logtool, /usr/bin/wmr-lcm-spy        tools (wrappers of /usr/lib/wmr/*)
#   /usr/lib/wmr/{logtool.py,wmr_tools.py,lcm-spy}    the tools' scripts, and the module logtool.py imports
#   /usr/share/wmr/lcmtypes/{python,wmr_lcmtypes.jar} the message types the tools decode with
#   /etc/wmr/{default,load20}.ini                     configurations (conffiles)
#   /etc/wmr/controller.env, /etc/wmr/can-can0.env    settings of the two units (conffiles)
#   /usr/lib/systemd/system/wmr-controller.service, wmr-can@.service
#   /usr/lib/sysusers.d/wmr.conf                      the system user wmr
#   /usr/lib/tmpfiles.d/wmr.conf                      its directories /var/lib/wmr, /var/log/wmr
#   /usr/lib/udev/rules.d/80-wmr-can.rules            brings CAN interfaces up when they appear
#   /usr/share/doc/wmr-controller/                    README and docs/*.md
#
# The package is built with CMAKE_INSTALL_PREFIX=/usr (the default here when
# none is given: the units name /usr/bin and /etc). With any other prefix the
# configuration goes to PREFIX/etc/wmr instead of /etc/wmr. A staged install:
#   DESTDIR=/tmp/root cmake --install build/release
# The simulator (wmr-sim-drives), tests and benchmarks are not installed.
if(CMAKE_INSTALL_PREFIX_INITIALIZED_TO_DEFAULT)
  set(CMAKE_INSTALL_PREFIX /usr CACHE PATH "Install prefix (the robot package: /usr)" FORCE)
endif()
include(GNUInstallDirs)
if(CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  set(WMR_INSTALL_CONFIG_DIR /etc/wmr)
else()
  set(WMR_INSTALL_CONFIG_DIR ${CMAKE_INSTALL_SYSCONFDIR}/wmr)
endif()
set(WMR_INSTALL_LIBEXEC_DIR lib/wmr)   # /usr/lib/wmr: scripts, the same on every architecture
set(WMR_INSTALL_SHARE_DIR ${CMAKE_INSTALL_DATADIR}/wmr)
set(WMR_INSTALL_DOC_DIR ${CMAKE_INSTALL_DATADIR}/doc/wmr-controller)
set(WMR_DEPLOY_DIR ${CMAKE_CURRENT_SOURCE_DIR}/tools/deploy)

# ---- programs (targets of firmware/ and tools/, when they are built) ----
# Deferred to the end of the configure: the targets' folders come after us
# in some builds, and install(TARGETS) of another folder's target is allowed.
function(wmr_install_targets)
  foreach(t wmr-controller wmr-plan wmr-cmd)
    if(TARGET ${t})
      install(TARGETS ${t} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT robot)
    endif()
  endforeach()
  # The generated message types, for wmr-logtool (Python) and wmr-lcm-spy (jar).
  if(TARGET wmr_lcmtypes_python AND WMR_LCM_PYTHON_DIR)
    install(DIRECTORY ${WMR_LCM_PYTHON_DIR}/ DESTINATION ${WMR_INSTALL_SHARE_DIR}/lcmtypes/python
            COMPONENT robot FILES_MATCHING PATTERN "*.py")
  endif()
  if(TARGET wmr_lcmtypes_java AND WMR_LCM_JAR)
    install(FILES ${WMR_LCM_JAR} DESTINATION ${WMR_INSTALL_SHARE_DIR}/lcmtypes COMPONENT robot)
  endif()
endfunction()
cmake_language(DEFER DIRECTORY ${CMAKE_SOURCE_DIR} CALL wmr_install_targets)

# ---- tools: scripts in /usr/lib/wmr, wrappers in /usr/bin ----
set(WMR_SHARE_DIR ${CMAKE_INSTALL_PREFIX}/${WMR_INSTALL_SHARE_DIR})
set(WMR_LIBEXEC_DIR ${CMAKE_INSTALL_PREFIX}/${WMR_INSTALL_LIBEXEC_DIR})
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/tools/logtool/logtool.py)
  # logtool.py imports wmr_tools (its LCM log reader) from its own folder
  install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/tools/logtool/logtool.py ${CMAKE_CURRENT_SOURCE_DIR}/tools/python/wmr_tools.py
          DESTINATION ${WMR_INSTALL_LIBEXEC_DIR} COMPONENT robot)
  configure_file(${WMR_DEPLOY_DIR}/wmr-logtool.in ${CMAKE_CURRENT_BINARY_DIR}/deploy/wmr-logtool @ONLY)
  install(PROGRAMS ${CMAKE_CURRENT_BINARY_DIR}/deploy/wmr-logtool
          DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT robot)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/tools/lcm-spy)
  install(PROGRAMS ${CMAKE_CURRENT_SOURCE_DIR}/tools/lcm-spy
          DESTINATION ${WMR_INSTALL_LIBEXEC_DIR} COMPONENT robot)
  configure_file(${WMR_DEPLOY_DIR}/wmr-lcm-spy.in ${CMAKE_CURRENT_BINARY_DIR}/deploy/wmr-lcm-spy @ONLY)
  install(PROGRAMS ${CMAKE_CURRENT_BINARY_DIR}/deploy/wmr-lcm-spy
          DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT robot)
endif()

# ---- configuration and unit settings (Debian conffiles) ----
file(GLOB WMR_CONFIG_FILES ${CMAKE_CURRENT_SOURCE_DIR}/config/*.ini)
list(SORT WMR_CONFIG_FILES)
set(WMR_ETC_FILES ${WMR_CONFIG_FILES} ${WMR_DEPLOY_DIR}/controller.env ${WMR_DEPLOY_DIR}/can-can0.env)
install(FILES ${WMR_ETC_FILES} DESTINATION ${WMR_INSTALL_CONFIG_DIR} COMPONENT robot)

# ---- systemd, sysusers, udev ----
install(FILES ${WMR_DEPLOY_DIR}/wmr-controller.service ${WMR_DEPLOY_DIR}/wmr-can@.service
        DESTINATION lib/systemd/system COMPONENT robot)
install(FILES ${WMR_DEPLOY_DIR}/wmr.sysusers DESTINATION lib/sysusers.d RENAME wmr.conf COMPONENT robot)
install(FILES ${WMR_DEPLOY_DIR}/wmr.tmpfiles DESTINATION lib/tmpfiles.d RENAME wmr.conf COMPONENT robot)
install(FILES ${WMR_DEPLOY_DIR}/80-wmr-can.rules DESTINATION lib/udev/rules.d COMPONENT robot)

# ---- documentation ----
file(GLOB WMR_DOC_FILES ${CMAKE_CURRENT_SOURCE_DIR}/docs/*.md)
install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/README.md ${WMR_DOC_FILES}
        DESTINATION ${WMR_INSTALL_DOC_DIR} COMPONENT robot)

# ---- CPack: one Debian package, amd64 (native build) or arm64 (cross-build) ----
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME wmr-controller)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_DESCRIPTION}")
set(CPACK_PACKAGE_CONTACT "wmr-controller maintainers <wmr@localhost>")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)   # wmr-controller_<version>_<arch>.deb
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64)$")
  set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE arm64)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64)$")
  set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE amd64)
endif()
# Dependencies by hand: dpkg-shlibdeps cannot inspect the cross-built arm64
# binaries on the build host. What the binaries link (libc, libm, pthread in
# libc6; libinih; C++ runtime for wmr-plan; LCM when the build has it;
# libcrypto for wmr-cmd) and what the units and tools call.
set(_wmr_deps "libc6 (>= 2.36)" "libinih1 (>= 55)" "iproute2" "systemd")
if(TARGET wmr-plan)
  list(APPEND _wmr_deps "libstdc++6 (>= 12)" "libgcc-s1")
endif()
# firmware/src/log links LCM into the controller when the build found it
# (natively liblcm-dev; cross, the arm64 sysroot of tools/arm64-sysroot): the
# package then depends on Debian's liblcm1 of its architecture, never bundles it.
if(TARGET wmr_log)
  list(APPEND _wmr_deps "liblcm1 (>= 1.3)")
endif()
# wmr-cmd signs commands with OpenSSL's libcrypto (firmware/src/svc)
if(TARGET wmr-cmd)
  list(APPEND _wmr_deps "libssl3 (>= 3.0)")
endif()
list(JOIN _wmr_deps ", " CPACK_DEBIAN_PACKAGE_DEPENDS)
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "python3, python3-numpy, python3-matplotlib, liblcm-java, libjchart2d-java, default-jre-headless, can-utils")
set(CPACK_DEBIAN_PACKAGE_SUGGESTS "rt-tests, linux-image-rt-arm64 | linux-image-rt-amd64")
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS OFF)
# conffiles: every file under /etc/wmr (kept across upgrades when edited).
set(_wmr_conffiles "")
if(WMR_INSTALL_CONFIG_DIR MATCHES "^/")
  foreach(f ${WMR_ETC_FILES})
    get_filename_component(n ${f} NAME)
    string(APPEND _wmr_conffiles "${WMR_INSTALL_CONFIG_DIR}/${n}\n")
  endforeach()
endif()
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/deploy/conffiles "${_wmr_conffiles}")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    ${CMAKE_CURRENT_BINARY_DIR}/deploy/conffiles
    ${WMR_DEPLOY_DIR}/postinst ${WMR_DEPLOY_DIR}/prerm ${WMR_DEPLOY_DIR}/postrm)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
set(CPACK_OUTPUT_FILE_PREFIX ${CMAKE_CURRENT_BINARY_DIR}/packages)
# The units name /usr/bin and /etc/wmr: refuse to package another layout (a
# build directory configured earlier with the default /usr/local, say).
set(WMR_CPACK_CONFIG_DIR ${WMR_INSTALL_CONFIG_DIR})
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/deploy/cpack-check.cmake
     "if(NOT \"${WMR_INSTALL_CONFIG_DIR}\" STREQUAL \"/etc/wmr\")\n"
     "  message(FATAL_ERROR \"wmr-controller package: configure with -DCMAKE_INSTALL_PREFIX=/usr "
     "(this build has ${CMAKE_INSTALL_PREFIX}: configuration would go to ${WMR_INSTALL_CONFIG_DIR})\")\n"
     "endif()\n")
set(CPACK_PROJECT_CONFIG_FILE ${CMAKE_CURRENT_BINARY_DIR}/deploy/cpack-check.cmake)
include(CPack)
