/* STM32F446RE: 512 KiB flash at 0x0800_0000, 128 KiB SRAM (SRAM1 + SRAM2) at
   0x2000_0000. `cargo xtask firmware --board nucleo-f446re` holds the image to a
   128 KiB flash / 32 KiB static RAM budget. */
MEMORY
{
  FLASH : ORIGIN = 0x08000000, LENGTH = 512K
  RAM   : ORIGIN = 0x20000000, LENGTH = 128K
}
