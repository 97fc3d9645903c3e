# CMake toolchain for the ATmega2560 with Debian's gcc-avr, binutils-avr and avr-libc.
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR avr)
find_program(CMAKE_C_COMPILER avr-gcc REQUIRED)
find_program(DUAV_AVR_OBJCOPY avr-objcopy REQUIRED)
find_program(DUAV_AVR_SIZE avr-size REQUIRED)
find_program(DUAV_AVR_NM avr-nm REQUIRED)
# A bare-metal target has no executables to run at configure time.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
