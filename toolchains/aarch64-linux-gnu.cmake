# Canopy cross toolchain: Debian multiarch, target aarch64 (arm64).
#
# Prerequisites (./toolchains/canopy test-arm64 installs them):
#   dpkg --add-architecture arm64
#   apt-get install g++-aarch64-linux-gnu qemu-user
#   apt-get install --no-remove libsuitesparse-dev:arm64 libgtest-dev:arm64 ...
#   yaml-cpp unpacked into build/sysroot-arm64 (-DCANOPY_SYSROOT=...)
#
# Target libraries come from Debian's multiarch packages (/usr/lib/aarch64-linux-gnu,
# headers in /usr/include and /usr/include/aarch64-linux-gnu); the cross compiler's
# own libc/libstdc++ live in /usr/aarch64-linux-gnu. Both roots are searched.

set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)

set(_canopy_triple aarch64-linux-gnu)

set(CMAKE_C_COMPILER ${_canopy_triple}-gcc)
set(CMAKE_CXX_COMPILER ${_canopy_triple}-g++)
set(CMAKE_LIBRARY_ARCHITECTURE ${_canopy_triple})

# "/" must come first: multiarch -dev packages install under /usr/lib/<triple>,
# Eigen's config under /usr/share/eigen3/cmake, GTest's under
# /usr/lib/<triple>/cmake/GTest.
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

# pkg-config (if the project uses it) must see the target's .pc files only.
set(ENV{PKG_CONFIG_LIBDIR} "/usr/lib/${_canopy_triple}/pkgconfig:/usr/share/pkgconfig")
unset(ENV{PKG_CONFIG_PATH})

# Run target binaries (tests, gtest discovery) under user-mode qemu.
# Use "-L /" and NOT "-L /usr/aarch64-linux-gnu": with libc6:arm64 installed the
# latter mixes the cross glibc with the multiarch one and threaded code hangs.
if(NOT DEFINED CMAKE_CROSSCOMPILING_EMULATOR)
  if(EXISTS /usr/bin/qemu-aarch64)
    set(CMAKE_CROSSCOMPILING_EMULATOR /usr/bin/qemu-aarch64;-L;/)
  elseif(EXISTS /usr/bin/qemu-aarch64-static)
    set(CMAKE_CROSSCOMPILING_EMULATOR /usr/bin/qemu-aarch64-static;-L;/)
  else()
    set(CMAKE_CROSSCOMPILING_EMULATOR qemu-aarch64;-L;/)
  endif()
endif()

unset(_canopy_triple)
