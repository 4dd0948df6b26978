/* TEST-ONLY stand-in for bcryptprimitives.dll, which wine 8.0 lacks. It is never
 * part of the FMU: real Windows (8 and newer) has bcryptprimitives.dll, and the FMU's
 * DLL imports ProcessPrng from it there (Rust's std uses it for random numbers, e.g.
 * HashMap seeds). tests/test_platforms.py compiles this with mingw-w64 and puts it next to
 * the test master's .exe under target/, where wine's DLL search finds it first.
 *
 *   x86_64-w64-mingw32-gcc -shared -o bcryptprimitives.dll bcryptprimitives_shim.c \
 *       bcryptprimitives_shim.def -lbcrypt
 */
#include <windows.h>
#include <bcrypt.h>

BOOL WINAPI ProcessPrng(PBYTE data, SIZE_T len) {
  /* BCryptGenRandom takes a ULONG length: fill in chunks. */
  while (len > 0) {
    ULONG chunk = len > 0x40000000 ? 0x40000000 : (ULONG)len;
    if (BCryptGenRandom(NULL, data, chunk, BCRYPT_USE_SYSTEM_PREFERRED_RNG) != 0) return FALSE;
    data += chunk;
    len -= chunk;
  }
  return TRUE;
}
