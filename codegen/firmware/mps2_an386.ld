/* mps2_an386.ld: memory map of the Arm MPS2+ AN386 image (Cortex-M4 with FPU) as QEMU's
 * "mps2-an386" board models it: 4 MB ZBT SSRAM1 at 0x00000000 (code, vector table at 0) and
 * 4 MB ZBT SSRAM2/3 at 0x20000000 (data, bss, stack). Used by codegen.firmware. */
ENTRY(Reset_Handler)

MEMORY
{
  CODE (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  RAM  (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

/* Stack of the firmware (bytes); painted at reset, scanned at the end of a run. */
PIL_STACK_SIZE = 0x10000;

SECTIONS
{
  .text :
  {
    KEEP(*(.isr_vector))
    *(.text .text.*)
    *(.rodata .rodata.*)
    . = ALIGN(4);
  } > CODE

  .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > CODE

  .data : ALIGN(8)
  {
    _data_start = .;
    *(.data .data.*)
    . = ALIGN(8);
    _data_end = .;
  } > RAM AT > CODE
  _data_load = LOADADDR(.data);

  .bss (NOLOAD) : ALIGN(8)
  {
    _bss_start = .;
    *(.bss .bss.* COMMON)
    . = ALIGN(8);
    _bss_end = .;
  } > RAM

  .stack (NOLOAD) : ALIGN(8)
  {
    _stack_bottom = .;
    . += PIL_STACK_SIZE;
    _stack_top = .;
  } > RAM
}
