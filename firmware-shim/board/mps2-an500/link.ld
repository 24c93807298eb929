/* QEMU's mps2-an500 (Cortex-M7): code in SSRAM1 at 0, data in SSRAM2/3 at 0x20000000. The
 * lengths are the STM32F767's (2 MB flash, 512 KB RAM), so an image that links here fits the
 * chip. */
MEMORY
{
    FLASH (rx) : ORIGIN = 0x00000000, LENGTH = 2048K
    RAM (rwx)  : ORIGIN = 0x20000000, LENGTH = 512K
}

ENTRY(Reset_Handler)

SECTIONS
{
    .text : {
        KEEP(*(.vectors))
        *(.text .text.*)
        *(.rodata .rodata.*)
        . = ALIGN(4);
    } > FLASH

    .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > FLASH

    _sidata = LOADADDR(.data);
    .data : {
        . = ALIGN(8);
        _sdata = .;
        *(.data .data.*)
        . = ALIGN(8);
        _edata = .;
    } > RAM AT > FLASH

    .bss (NOLOAD) : {
        . = ALIGN(8);
        _sbss = .;
        *(.bss .bss.* COMMON)
        . = ALIGN(8);
        _ebss = .;
    } > RAM

    /* One stack for thread mode and every handler (MSP), painted so the high-water mark can
     * be read off. 32 KB: setting up the simulated motors builds their 12 KB state on the
     * stack once; the running robot needs far less (the README's figure). */
    .stack (NOLOAD) : {
        . = ALIGN(8);
        _stack_bottom = .;
        . = . + 32K;
        _stack_top = .;
    } > RAM

}
