# Cross-build for the robot computer's aarch64 processor with Debian's
# gcc-aarch64-linux-gnu; target libraries (libinih, GoogleTest) come from
# Debian's arm64 multiarch packages (tools/bootstrap), LCM from Debian's arm64
# packages unpacked into a sysroot in the build tree (tools/arm64-sysroot, run
# by the configure step: CMakeLists.txt). Tests run under qemu-user
# (CMAKE_CROSSCOMPILING_EMULATOR).
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)

# The LCM sysroot: liblcm-dev:arm64 cannot be installed beside the host's
# liblcm-bin (tools/arm64-sysroot says why). Empty: a build without LCM.
# Passed on to try_compile() projects, whose CMAKE_BINARY_DIR is another.
set(WMR_ARM64_SYSROOT "${CMAKE_BINARY_DIR}/sysroot" CACHE PATH
    "arm64 LCM sysroot made by tools/arm64-sysroot at configure time (empty: no LCM)")
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES WMR_ARM64_SYSROOT)
set(_wmr_sysroot_libs "")
if(WMR_ARM64_SYSROOT)
  set(_wmr_sysroot_libs "${WMR_ARM64_SYSROOT}/usr/lib/aarch64-linux-gnu:${WMR_ARM64_SYSROOT}/lib/aarch64-linux-gnu")
endif()

set(CMAKE_FIND_ROOT_PATH /usr/aarch64-linux-gnu /usr/lib/aarch64-linux-gnu ${WMR_ARM64_SYSROOT})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)   # lcm-gen, javac: the host's
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)
# pkg-config: the multiarch .pc files, and the sysroot's lcm.pc (its prefix is the sysroot's)
set(ENV{PKG_CONFIG_LIBDIR} /usr/lib/aarch64-linux-gnu/pkgconfig:/usr/share/pkgconfig)
if(WMR_ARM64_SYSROOT)
  set(ENV{PKG_CONFIG_LIBDIR} "${WMR_ARM64_SYSROOT}/usr/lib/aarch64-linux-gnu/pkgconfig:$ENV{PKG_CONFIG_LIBDIR}")
  # liblcm.so.1 needs libglib-2.0.so.0 (and it libpcre2-8.so.0): the linker finds them here
  set(CMAKE_EXE_LINKER_FLAGS_INIT "-Wl,-rpath-link,${_wmr_sysroot_libs}")
  set(CMAKE_SHARED_LINKER_FLAGS_INIT "-Wl,-rpath-link,${_wmr_sysroot_libs}")
endif()

# qemu-user runs the programs against Debian's arm64 multiarch C library
# (libc6:arm64, /lib/ld-linux-aarch64.so.1; tools/debian-packages.txt), not
# against the cross toolchain's (-L /usr/aarch64-linux-gnu): under qemu-user
# 7.2, libc6-arm64-cross 2.36-8cross1 never returns from the first
# pthread_create (a 5-line program hangs; with libc6:arm64 2.36-9+deb12u15 it
# does not), and the logger is a thread. The sysroot's libraries reach the
# guest's dynamic loader through -E LD_LIBRARY_PATH (libglib, which
# liblcm.so.1 needs, is on no RUNPATH).
set(CMAKE_CROSSCOMPILING_EMULATOR qemu-aarch64)
if(WMR_ARM64_SYSROOT)
  list(APPEND CMAKE_CROSSCOMPILING_EMULATOR -E "LD_LIBRARY_PATH=${_wmr_sysroot_libs}")
endif()
