/* STM32F405/407 (512 KiB or 1 MiB flash, 128 KiB SRAM, 64 KiB CCM). Flash sectors 0..5
 * (256 KiB, issue 9's budget: the link fails beyond it) hold the image; sector 6 (0x08040000,
 * 128 KiB) is the model slot, flashed on its own (see docs/hardware.md). Both lie inside the
 * 512 KiB parts' flash too (STM32F407VE/ZE, F405OE), where 1 MiB's last sector does not exist. The first 64 bytes of SRAM are a boot block kept across resets (the
 * launch mode word QEMU writes, the fault record of the last crash). */
ENTRY(Reset_Handler)

MEMORY
{
  FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 256K
  MODEL (r)   : ORIGIN = 0x08040000, LENGTH = 128K
  BOOT (rw)   : ORIGIN = 0x20000000, LENGTH = 64
  RAM (rwx)   : ORIGIN = 0x20000040, LENGTH = 128K - 64
  CCM (rw)    : ORIGIN = 0x10000000, LENGTH = 64K
}

_stack_size = 8K;

SECTIONS
{
  .isr_vector : { KEEP(*(.isr_vector)) } > FLASH
  .text : {
    *(.text*)
    *(.rodata*)
    . = ALIGN(4);
  } > FLASH
  .ARM.exidx : { *(.ARM.exidx*) } > FLASH

  .model_slot (NOLOAD) : { _model_slot = .; } > MODEL

  .boot_block (NOLOAD) : { *(.boot_block) } > BOOT

  .data : {
    _sdata = .;
    *(.data*)
    . = ALIGN(4);
    _edata = .;
  } > RAM AT > FLASH
  _sidata = LOADADDR(.data);

  .bss (NOLOAD) : {
    _sbss = .;
    *(.bss*)
    *(COMMON)
    . = ALIGN(8);
    _ebss = .;
  } > RAM

  .stack (NOLOAD) : {
    . = ALIGN(32); /* its lowest 32 bytes are the MPU's guard region (stm32f4_startup.c) */
    _sstack = .;
    . += _stack_size;
    _estack = .;
  } > RAM

  /* bench-mode scratch only (a copy of the controller): not part of the running firmware */
  .ccm (NOLOAD) : { *(.ccm*) } > CCM

  /DISCARD/ : { *(.ARM.attributes) }
}
