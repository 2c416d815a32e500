/*
 * semihost.h - Arm semihosting output and exit for the target tests (QEMU
 * -semihosting-config enable=on,target=native). Arm "Semihosting for AArch32 and AArch64"
 * v3: SYS_WRITE0 (0x04), SYS_EXIT_EXTENDED (0x20) with ADP_Stopped_ApplicationExit (0x20026).
 * A tiny formatter instead of newlib's printf keeps the test images free of heap and stdio.
 */
#ifndef TGT_SEMIHOST_H
#define TGT_SEMIHOST_H

#include <stdint.h>

void sh_puts(const char *s);
void sh_put_u32(uint32_t v);
void sh_put_i32(int32_t v);
/* Scientific notation with 6 significant digits, enough to read float32 differences. */
void sh_put_f32(float v);
__attribute__((noreturn)) void sh_exit(int code);

#endif /* TGT_SEMIHOST_H */
