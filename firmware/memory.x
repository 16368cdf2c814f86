/* QEMU mps2-an386: 4 MiB ZBT SSRAM for code at 0, 4 MiB SRAM for data at 0x2000_0000.
   The image is far smaller (see `cargo xtask firmware` for text/data/bss). */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
