/* TEST ONLY: loads the panic probe (see Cargo.toml) and calls it at a few depths.
 *   driver LIBRARY    prints `depth D: R` for each call (R: the probe's result, 0 when
 *                     the panic was caught with its message and all its destructors
 *                     ran), then `caught N of M`; exits 0 only if every one was caught.
 * A platform whose unwinding is broken aborts inside the first call. */
#include <dlfcn.h>
#include <stdio.h>

int main(int argc, char **argv) {
  if (argc != 2) {
    fprintf(stderr, "usage: %s LIBRARY\n", argv[0]);
    return 2;
  }
  void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
  if (!lib) {
    fprintf(stderr, "cannot load %s: %s\n", argv[1], dlerror());
    return 2;
  }
  int (*probe)(unsigned);
  *(void **)&probe = dlsym(lib, "panic_probe");
  if (!probe) {
    fprintf(stderr, "%s does not export panic_probe\n", argv[1]);
    return 2;
  }
  static const unsigned depths[] = {0, 3, 20};
  int caught = 0, n = (int)(sizeof depths / sizeof depths[0]);
  for (int i = 0; i < n; i++) {
    int r = probe(depths[i]);
    printf("depth %u: %d\n", depths[i], r);
    fflush(stdout);
    caught += r == 0;
  }
  printf("caught %d of %d\n", caught, n);
  return caught == n ? 0 : 1;
}
