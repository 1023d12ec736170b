/* QEMU mps2-an500 (Cortex-M7): 4 MB code memory at 0x0; RAM at 0x2000_0000 is 4 MB on the board,
   shrunk to 512K to behave like a real part's on-chip SRAM. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 512K
}
