/* STM32F446RE: 512 KiB flash at 0x0800_0000, 128 KiB SRAM (SRAM1 + SRAM2) at
   0x2000_0000. The image gets the first 256 KiB (sectors 0-5); sectors 6 and 7
   (0x0804_0000, 0x0806_0000, 128 KiB each) are the configuration store's two slots
   (`board::nucleo_f446re::STORE_LAYOUT`), so the image must never reach them.
   `cargo xtask firmware --board nucleo-f446re` holds the image to a 160 KiB flash /
   32 KiB static RAM budget. */
MEMORY
{
  FLASH : ORIGIN = 0x08000000, LENGTH = 256K
  RAM   : ORIGIN = 0x20000000, LENGTH = 128K
}
