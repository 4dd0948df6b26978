/* A minimal FMI 3.0 Co-Simulation master in C, the FMI 3.0 twin of fmi_master.c: it
 * loads the FMU binary at run time (LoadLibrary on Windows, dlopen elsewhere), looks
 * up the fmi3 functions by name and drives them through the C API.
 *
 * tests/test_fmu_fmi3.py compiles it with mingw-w64 for
 * binaries/x86_64-windows/QzsIsolator.dll, run under wine, and with the host's gcc for
 * binaries/x86_64-linux/QzsIsolator.so, and compares what the two print;
 * tests/test_platforms.py compiles it with zig for binaries/aarch64-linux/QzsIsolator.so,
 * run under qemu-aarch64, and compares that with the same master run on the host.
 *
 *   fmi3_master LIBRARY TOKEN plain|events|early   the DefaultExperiment (0..2 s, 1 ms
 *       steps, tolerance 1e-8); `events` with eventModeUsed, `early` also with
 *       earlyReturnAllowed (the next step starts where an early return ended)
 *   fmi3_master LIBRARY TOKEN checks               a few refusals the FMU must make
 *
 * Results are printed as `name hexbits decimal` (exact bits, then for people), and
 * `early_returns N`, `events N`; checks print `ok NAME` or `FAIL NAME`, exit code 1 on
 * any failure.
 */
#define __USE_MINGW_ANSI_STDIO 1 /* mingw: C99 printf (%llx, exact %.17e) */
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <windows.h>
typedef HMODULE Library;
static Library open_library(const char *path) { return LoadLibraryA(path); }
static void *symbol(Library lib, const char *name) { return (void *)GetProcAddress(lib, name); }
#else
#include <dlfcn.h>
typedef void *Library;
static Library open_library(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *symbol(Library lib, const char *name) { return dlsym(lib, name); }
#endif

/* ---- The FMI 3.0 C types used (fmi3PlatformTypes.h, fmi3FunctionTypes.h) ---- */
typedef void *fmi3Instance;
typedef void *fmi3InstanceEnvironment;
typedef uint32_t fmi3ValueReference;
typedef double fmi3Float64;
typedef float fmi3Float32;
typedef bool fmi3Boolean;
typedef const char *fmi3String;
typedef enum { fmi3OK, fmi3Warning, fmi3Discard, fmi3Error, fmi3Fatal } fmi3Status;
typedef void (*fmi3LogMessageCallback)(fmi3InstanceEnvironment, fmi3Status, fmi3String,
                                       fmi3String);
typedef void (*fmi3IntermediateUpdateCallback)(fmi3InstanceEnvironment, fmi3Float64,
                                               fmi3Boolean, fmi3Boolean, fmi3Boolean,
                                               fmi3Boolean, fmi3Boolean *, fmi3Float64 *);

static struct {
  fmi3Instance (*InstantiateCoSimulation)(fmi3String, fmi3String, fmi3String, fmi3Boolean,
                                          fmi3Boolean, fmi3Boolean, fmi3Boolean,
                                          const fmi3ValueReference[], size_t,
                                          fmi3InstanceEnvironment, fmi3LogMessageCallback,
                                          fmi3IntermediateUpdateCallback);
  void (*FreeInstance)(fmi3Instance);
  fmi3Status (*EnterInitializationMode)(fmi3Instance, fmi3Boolean, fmi3Float64, fmi3Float64,
                                        fmi3Boolean, fmi3Float64);
  fmi3Status (*ExitInitializationMode)(fmi3Instance);
  fmi3Status (*EnterEventMode)(fmi3Instance);
  fmi3Status (*EnterStepMode)(fmi3Instance);
  fmi3Status (*UpdateDiscreteStates)(fmi3Instance, fmi3Boolean *, fmi3Boolean *, fmi3Boolean *,
                                     fmi3Boolean *, fmi3Boolean *, fmi3Float64 *);
  fmi3Status (*DoStep)(fmi3Instance, fmi3Float64, fmi3Float64, fmi3Boolean, fmi3Boolean *,
                       fmi3Boolean *, fmi3Boolean *, fmi3Float64 *);
  fmi3Status (*GetFloat64)(fmi3Instance, const fmi3ValueReference[], size_t, fmi3Float64[],
                           size_t);
  fmi3Status (*GetFloat32)(fmi3Instance, const fmi3ValueReference[], size_t, fmi3Float32[],
                           size_t);
  fmi3Status (*SetFloat64)(fmi3Instance, const fmi3ValueReference[], size_t,
                           const fmi3Float64[], size_t);
  fmi3Status (*Terminate)(fmi3Instance);
} fmi;

static const char *token;
static int logged; /* messages seen since the last reset */

static void log_message(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                        fmi3String message) {
  (void)env;
  (void)status;
  (void)category;
  (void)message;
  logged++;
}

static void load(const char *path) {
  Library lib = open_library(path);
  if (!lib) {
    fprintf(stderr, "cannot load %s\n", path);
    exit(2);
  }
#define LOAD(f)                                                                  \
  do {                                                                           \
    *(void **)(&fmi.f) = symbol(lib, "fmi3" #f);                                 \
    if (!fmi.f) {                                                                \
      fprintf(stderr, "%s does not export fmi3" #f "\n", path);                 \
      exit(2);                                                                   \
    }                                                                            \
  } while (0)
  LOAD(InstantiateCoSimulation);
  LOAD(FreeInstance);
  LOAD(EnterInitializationMode);
  LOAD(ExitInitializationMode);
  LOAD(EnterEventMode);
  LOAD(EnterStepMode);
  LOAD(UpdateDiscreteStates);
  LOAD(DoStep);
  LOAD(GetFloat64);
  LOAD(GetFloat32);
  LOAD(SetFloat64);
  LOAD(Terminate);
}

static fmi3Instance instantiate(bool event_mode, bool early_return) {
  fmi3Instance c = fmi.InstantiateCoSimulation("master", token, NULL, false, false, event_mode,
                                               early_return, NULL, 0, NULL, log_message, NULL);
  if (!c) {
    fprintf(stderr, "fmi3InstantiateCoSimulation failed\n");
    exit(2);
  }
  return c;
}

static void must(fmi3Status s, const char *what) {
  if (s != fmi3OK) {
    fprintf(stderr, "%s returned %d\n", what, (int)s);
    exit(2);
  }
}

static void print_value(const char *name, double v) {
  uint64_t b;
  memcpy(&b, &v, sizeof b);
  printf("%s %016llx %.17e\n", name, (unsigned long long)b, v);
}

static void event_iteration(fmi3Instance c) {
  fmi3Boolean need = true, terminate, nominals, values, defined;
  fmi3Float64 next;
  while (need) must(fmi.UpdateDiscreteStates(c, &need, &terminate, &nominals, &values, &defined,
                                             &next), "fmi3UpdateDiscreteStates");
}

/* The value references (the FMI 2.0 ones: src/fmi/variables.rs). */
enum { VR_A_BASE = 200, VR_X = 300, VR_E_DISSIPATED = 306, VR_X_MAX = 307, VR_X_MIN = 308 };

static int run(bool event_mode, bool early_return) {
  fmi3Instance c = instantiate(event_mode, early_return);
  must(fmi.EnterInitializationMode(c, true, 1e-8, 0.0, true, 2.0), "fmi3EnterInitializationMode");
  must(fmi.ExitInitializationMode(c), "fmi3ExitInitializationMode");
  if (event_mode) {
    event_iteration(c);
    must(fmi.EnterStepMode(c), "fmi3EnterStepMode");
  }
  double t = 0.0;
  int i = 0, early_returns = 0, events = 0;
  while (i < 2000) {
    double next = (i + 1) * 1e-3;
    fmi3Boolean handle = false, terminate = false, early = false;
    fmi3Float64 last = 0.0;
    must(fmi.DoStep(c, t, next - t, true, &handle, &terminate, &early, &last), "fmi3DoStep");
    if (early) {
      early_returns++;
      t = last;
    } else {
      t = next;
      i++;
    }
    if (handle) {
      events++;
      must(fmi.EnterEventMode(c), "fmi3EnterEventMode");
      event_iteration(c);
      must(fmi.EnterStepMode(c), "fmi3EnterStepMode");
    }
  }
  const fmi3ValueReference vrs[4] = {VR_X_MAX, VR_X_MIN, VR_X, VR_E_DISSIPATED};
  fmi3Float64 y[4];
  must(fmi.GetFloat64(c, vrs, 4, y, 4), "fmi3GetFloat64");
  print_value("t", t);
  print_value("x_max", y[0]);
  print_value("x_min", y[1]);
  print_value("x", y[2]);
  print_value("E_dissipated", y[3]);
  printf("early_returns %d\nevents %d\n", early_returns, events);
  must(fmi.Terminate(c), "fmi3Terminate");
  fmi.FreeInstance(c);
  return 0;
}

static int failed;

static void check(bool ok, const char *name) {
  printf("%s %s\n", ok ? "ok" : "FAIL", name);
  if (!ok) failed++;
}

static int checks(void) {
  fmi3Instance c = fmi.InstantiateCoSimulation("master", "{wrong}", NULL, false, false, false,
                                               false, NULL, 0, NULL, log_message, NULL);
  check(c == NULL, "wrong_token_is_refused");
  c = instantiate(false, false);
  must(fmi.EnterInitializationMode(c, false, 0.0, 0.0, false, 0.0), "fmi3EnterInitializationMode");
  const fmi3ValueReference a_base = VR_A_BASE;
  const fmi3Float64 nan = strtod("nan", NULL);
  logged = 0;
  check(fmi.SetFloat64(c, &a_base, 1, &nan, 1) == fmi3Error && logged > 0, "nan_input_is_refused");
  fmi.FreeInstance(c);
  c = instantiate(false, false);
  must(fmi.EnterInitializationMode(c, false, 0.0, 0.0, false, 0.0), "fmi3EnterInitializationMode");
  must(fmi.ExitInitializationMode(c), "fmi3ExitInitializationMode");
  fmi3Boolean h, te, e;
  fmi3Float64 last;
  logged = 0;
  check(fmi.DoStep(c, 1.0, 1e-3, true, &h, &te, &e, &last) == fmi3Error && logged > 0,
        "step_from_the_wrong_time_is_refused");
  fmi.FreeInstance(c);
  c = instantiate(false, false);
  must(fmi.EnterInitializationMode(c, false, 0.0, 0.0, false, 0.0), "fmi3EnterInitializationMode");
  must(fmi.ExitInitializationMode(c), "fmi3ExitInitializationMode");
  const fmi3ValueReference x = VR_X;
  fmi3Float32 f;
  logged = 0;
  check(fmi.GetFloat32(c, &x, 1, &f, 1) == fmi3Error && logged > 0, "float32_is_refused");
  fmi.FreeInstance(c);
  c = instantiate(false, false);
  must(fmi.EnterInitializationMode(c, false, 0.0, 0.0, false, 0.0), "fmi3EnterInitializationMode");
  must(fmi.ExitInitializationMode(c), "fmi3ExitInitializationMode");
  logged = 0;
  check(fmi.EnterEventMode(c) == fmi3Error && logged > 0, "event_mode_without_eventModeUsed");
  fmi.FreeInstance(c);
  printf("checks: %d failing\n", failed);
  return failed ? 1 : 0;
}

int main(int argc, char **argv) {
  if (argc != 4) {
    fprintf(stderr, "usage: %s LIBRARY TOKEN plain|events|early|checks\n", argv[0]);
    return 2;
  }
  token = argv[2];
  load(argv[1]);
  if (strcmp(argv[3], "plain") == 0) return run(false, false);
  if (strcmp(argv[3], "events") == 0) return run(true, false);
  if (strcmp(argv[3], "early") == 0) return run(true, true);
  if (strcmp(argv[3], "checks") == 0) return checks();
  fprintf(stderr, "unknown command %s\n", argv[3]);
  return 2;
}
