# Post-build check of the firmware ELF (cmake -P): prints its flash and RAM use, fails when it
# links any heap allocator or exceeds the flash or RAM budget.
# Inputs: ELF, AVR_SIZE, AVR_NM, MCU, FLASH_BUDGET, RAM_SIZE, STACK_RESERVE.
execute_process(COMMAND "${AVR_SIZE}" -C "--mcu=${MCU}" "${ELF}" RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${AVR_SIZE} failed on ${ELF}")
endif()

execute_process(COMMAND "${AVR_SIZE}" -A -d "${ELF}" OUTPUT_VARIABLE sections RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${AVR_SIZE} -A failed on ${ELF}")
endif()
foreach(name text data bss noinit)
  set(size_${name} 0)
  if(sections MATCHES "\n\\.${name}[ \t]+([0-9]+)")
    set(size_${name} ${CMAKE_MATCH_1})
  endif()
endforeach()
math(EXPR flash "${size_text} + ${size_data}")
math(EXPR ram "${size_data} + ${size_bss} + ${size_noinit}")
math(EXPR ram_budget "${RAM_SIZE} - ${STACK_RESERVE}")
message(STATUS "duav firmware: flash ${flash} of ${FLASH_BUDGET} bytes, static RAM ${ram} of "
               "${ram_budget} bytes (${STACK_RESERVE} kept for the stack)")
if(flash GREATER FLASH_BUDGET)
  message(FATAL_ERROR "firmware flash use ${flash} exceeds the budget of ${FLASH_BUDGET} bytes")
endif()
if(ram GREATER ram_budget)
  message(FATAL_ERROR "firmware static RAM use ${ram} exceeds the budget of ${ram_budget} bytes")
endif()

# No dynamic allocation: none of avr-libc's allocator may be linked in (the heap would grow into
# the stack without any check on this chip).
execute_process(COMMAND "${AVR_NM}" "${ELF}" OUTPUT_VARIABLE symbols RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${AVR_NM} failed on ${ELF}")
endif()
foreach(fn malloc calloc realloc free __malloc_heap_start __brkval)
  if(symbols MATCHES "[ \t]${fn}\n")
    message(FATAL_ERROR "firmware links ${fn}: dynamic allocation is not allowed")
  endif()
endforeach()
