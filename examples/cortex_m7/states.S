/* states.S -- the recorded states in the firmware's read-only memory: build/states.bin (states.py; the
 * format of sim_harness/bench/tick.py write_states: T, then per tick q, v, q_min, v_min, com_pos, wheel_pos,
 * stance, all doubles), found on the assembler's include path (-Wa,-I). */
    .section .rodata.fw_states, "a", %progbits
    .balign 8
    .global fw_states
fw_states:
    .incbin "states.bin"
    .global fw_states_end
fw_states_end:
