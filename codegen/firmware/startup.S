/* startup.S: reset and fault entry of the PIL firmware (Cortex-M4, mps2-an386).
 * Reset: copy .data, zero .bss, paint the stack below the reset SP with PIL_PAINT (scanned by
 * pil_stack_low in main.c for the high-water mark), enable the FPU (CP10, CP11 full access),
 * call main, exit with its return code. Any fault enters pil_fault (main.c) with its kind and the
 * stacked exception frame; pil_fault reports over semihosting and exits non-zero.
 * pil_mark_begin / pil_mark_end: empty functions whose first instruction the instruction-counting
 * QEMU plugin (insn_count.c) watches. */
    .syntax unified
    .cpu cortex-m4
    .thumb

#ifndef PIL_PAINT
#error "PIL_PAINT: the stack paint word, passed by codegen.firmware"
#endif
    .equ CPACR, 0xE000ED88

    .section .isr_vector, "a", %progbits
    .align 2
    .global pil_vectors
pil_vectors:
    .word _stack_top
    .word Reset_Handler
    .word NMI_Handler
    .word HardFault_Handler
    .word MemManage_Handler
    .word BusFault_Handler
    .word UsageFault_Handler
    .word 0, 0, 0, 0
    .word Other_Handler          /* SVCall */
    .word Other_Handler          /* DebugMonitor */
    .word 0
    .word Other_Handler          /* PendSV */
    .word Other_Handler          /* SysTick */
    .rept 32
    .word Other_Handler          /* external interrupts */
    .endr

    .text
    .thumb_func
    .global Reset_Handler
    .type Reset_Handler, %function
Reset_Handler:
    ldr r0, =_data_load
    ldr r1, =_data_start
    ldr r2, =_data_end
1:  cmp r1, r2
    bhs 2f
    ldr r3, [r0], #4
    str r3, [r1], #4
    b 1b
2:  ldr r1, =_bss_start
    ldr r2, =_bss_end
    movs r3, #0
3:  cmp r1, r2
    bhs 4f
    str r3, [r1], #4
    b 3b
4:  ldr r1, =_stack_bottom
    mov r2, sp
    ldr r3, =PIL_PAINT
5:  cmp r1, r2
    bhs 6f
    str r3, [r1], #4
    b 5b
6:  ldr r0, =CPACR
    ldr r1, [r0]
    orr r1, r1, #(0xF << 20)
    str r1, [r0]
    dsb
    isb
    bl main
    bl pil_exit
7:  b 7b
    .size Reset_Handler, . - Reset_Handler

    .macro FAULT name, kind
    .thumb_func
    .global \name
    .type \name, %function
\name:
    movs r0, #\kind
    tst lr, #4
    ite eq
    mrseq r1, msp
    mrsne r1, psp
    b pil_fault
    .size \name, . - \name
    .endm

    FAULT NMI_Handler, 1
    FAULT HardFault_Handler, 2
    FAULT MemManage_Handler, 3
    FAULT BusFault_Handler, 4
    FAULT UsageFault_Handler, 5
    FAULT Other_Handler, 6

    .section .text.pil_mark_begin, "ax", %progbits
    .thumb_func
    .global pil_mark_begin
    .type pil_mark_begin, %function
pil_mark_begin:
    bx lr
    .size pil_mark_begin, . - pil_mark_begin

    .section .text.pil_mark_end, "ax", %progbits
    .thumb_func
    .global pil_mark_end
    .type pil_mark_end, %function
pil_mark_end:
    bx lr
    .size pil_mark_end, . - pil_mark_end
