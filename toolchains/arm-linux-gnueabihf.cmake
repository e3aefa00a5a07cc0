# Canopy cross toolchain: Debian multiarch, target 32-bit ARM hard-float (armhf).
#
# Prerequisites (./toolchains/canopy test-armhf installs them):
#   dpkg --add-architecture armhf
#   apt-get install g++-arm-linux-gnueabihf qemu-user
#   apt-get install --no-remove libsuitesparse-dev:armhf libgtest-dev:armhf ...
#   yaml-cpp unpacked into build/sysroot-armhf (-DCANOPY_SYSROOT=...)
#
# See aarch64-linux-gnu.cmake for the layout of the search roots.

set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR armv7l)

set(_canopy_triple arm-linux-gnueabihf)

set(CMAKE_C_COMPILER ${_canopy_triple}-gcc)
set(CMAKE_CXX_COMPILER ${_canopy_triple}-g++)
set(CMAKE_LIBRARY_ARCHITECTURE ${_canopy_triple})

# Target flags go into the *_INIT variables, from which CMake seeds the
# CMAKE_<LANG>_FLAGS cache entries (CFLAGS/CXXFLAGS from the environment are
# added to them). Do not pass -DCMAKE_CXX_FLAGS=... on the command line for a
# new armhf build dir: a user-set cache value silently replaces these flags
# (the compiler's defaults, armv7-a/VFPv3-D16/Thumb-2 hard-float, then apply,
# so no NEON). Use CXXFLAGS=... in the environment to add flags instead.
# -Wno-psabi silences GCC's "parameter passing ... changed in GCC 7.1" notes,
# which Eigen's fixed-size types trigger by the hundreds on ARM.
set(_canopy_arm_flags "-march=armv7-a -mfpu=neon-vfpv4 -mfloat-abi=hard")
set(CMAKE_C_FLAGS_INIT "${_canopy_arm_flags}")
set(CMAKE_CXX_FLAGS_INIT "${_canopy_arm_flags} -Wno-psabi")

set(CMAKE_FIND_ROOT_PATH / /usr/${_canopy_triple})
# Libraries whose -dev package is not Multi-Arch (yaml-cpp) are unpacked into a sysroot folder
# instead (toolchains/canopy stages it and passes -DCANOPY_SYSROOT=...); the test binaries find
# them at run time through the build tree's RPATH.
if(CANOPY_SYSROOT)
  list(APPEND CMAKE_FIND_ROOT_PATH ${CANOPY_SYSROOT})
endif()
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES CANOPY_SYSROOT)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)

set(ENV{PKG_CONFIG_LIBDIR} "/usr/lib/${_canopy_triple}/pkgconfig:/usr/share/pkgconfig")
unset(ENV{PKG_CONFIG_PATH})

# "-L /" with the multiarch loader (/lib/ld-linux-armhf.so.3 from libc6:armhf),
# never "-L /usr/arm-linux-gnueabihf" (mixed glibc builds, threaded code hangs).
if(NOT DEFINED CMAKE_CROSSCOMPILING_EMULATOR)
  if(EXISTS /usr/bin/qemu-arm)
    set(CMAKE_CROSSCOMPILING_EMULATOR /usr/bin/qemu-arm;-L;/)
  elseif(EXISTS /usr/bin/qemu-arm-static)
    set(CMAKE_CROSSCOMPILING_EMULATOR /usr/bin/qemu-arm-static;-L;/)
  else()
    set(CMAKE_CROSSCOMPILING_EMULATOR qemu-arm;-L;/)
  endif()
endif()

unset(_canopy_arm_flags)
unset(_canopy_triple)
