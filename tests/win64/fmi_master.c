/* A minimal FMI 2.0 Co-Simulation master in C, as a Windows importer would be:
 * it loads the FMU binary at run time (LoadLibrary on Windows, dlopen elsewhere),
 * looks up the fmi2 functions by name and drives them through the C API.
 *
 * tests/test_platforms.py compiles it three times from this one source: with
 * mingw-w64 for binaries/win64/QzsIsolator.dll, run under wine, with zig for
 * binaries/aarch64-linux/QzsIsolator.so, run under qemu-aarch64, and with the host's
 * gcc for binaries/linux64/QzsIsolator.so, and compares what they print.
 *
 *   fmi_master LIBRARY GUID default   the DefaultExperiment: 0..2 s, 1 ms steps,
 *                                     tolerance 1e-8
 *   fmi_master LIBRARY GUID base      a base-excited case: body at rest, a half-sine
 *                                     a_base pulse, held constant over each step
 *   fmi_master LIBRARY GUID checks    calling-sequence and bad-input checks (a subset
 *                                     of tests/fmi_robustness.rs)
 *
 * Results are printed one per line as `name hexbits decimal`: the IEEE-754 bits make
 * the comparison exact, the decimal is for people. The checks print `ok NAME` or
 * `FAIL NAME: why`, then `checks: N ok, M failing`; the exit code is 1 if any failed.
 */
#define __USE_MINGW_ANSI_STDIO 1 /* mingw: C99 printf (%llx, exact %.17e), not msvcrt's */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <windows.h>
typedef HMODULE Library;
static Library open_library(const char *path) {
  /* The standard search order for the DLL's imports: the .exe's folder first (where
   * the tests put the bcryptprimitives shim for wine), then the system folders. */
  return LoadLibraryA(path);
}
static void *symbol(Library lib, const char *name) {
  return (void *)GetProcAddress(lib, name);
}
#else
#include <dlfcn.h>
typedef void *Library;
static Library open_library(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *symbol(Library lib, const char *name) { return dlsym(lib, name); }
#endif

/* ---- The FMI 2.0 C types (fmi2TypesPlatform.h, fmi2FunctionTypes.h of FMI 2.0.4) ---- */
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef const char *fmi2String;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
#define fmi2True 1
#define fmi2False 0

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String,
                                   fmi2String, ...);
typedef struct {
  fmi2CallbackLogger logger;
  void *(*allocateMemory)(size_t, size_t);
  void (*freeMemory)(void *);
  void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
  fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

static struct {
  const char *(*GetVersion)(void);
  const char *(*GetTypesPlatform)(void);
  fmi2Component (*Instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String,
                               const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
  void (*FreeInstance)(fmi2Component);
  fmi2Status (*SetupExperiment)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean,
                                fmi2Real);
  fmi2Status (*EnterInitializationMode)(fmi2Component);
  fmi2Status (*ExitInitializationMode)(fmi2Component);
  fmi2Status (*Terminate)(fmi2Component);
  fmi2Status (*Reset)(fmi2Component);
  fmi2Status (*GetReal)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
  fmi2Status (*SetReal)(fmi2Component, const fmi2ValueReference *, size_t, const fmi2Real *);
  fmi2Status (*GetInteger)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Integer *);
  fmi2Status (*SetInteger)(fmi2Component, const fmi2ValueReference *, size_t,
                           const fmi2Integer *);
  fmi2Status (*GetBoolean)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Boolean *);
  fmi2Status (*GetFMUstate)(fmi2Component, fmi2FMUstate *);
  fmi2Status (*SetFMUstate)(fmi2Component, fmi2FMUstate);
  fmi2Status (*FreeFMUstate)(fmi2Component, fmi2FMUstate *);
  fmi2Status (*SerializedFMUstateSize)(fmi2Component, fmi2FMUstate, size_t *);
  fmi2Status (*SerializeFMUstate)(fmi2Component, fmi2FMUstate, fmi2Byte *, size_t);
  fmi2Status (*DeSerializeFMUstate)(fmi2Component, const fmi2Byte *, size_t, fmi2FMUstate *);
  fmi2Status (*GetDirectionalDerivative)(fmi2Component, const fmi2ValueReference *, size_t,
                                         const fmi2ValueReference *, size_t, const fmi2Real *,
                                         fmi2Real *);
  fmi2Status (*DoStep)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
} fmi;

/* Value references (src/fmi/variables.rs; stable, they are the FMU's interface). */
enum {
  VR_M = 0, VR_B0 = 14, VR_V_START = 18, VR_FRICTION_MODEL = 101, VR_A_BASE = 200,
  VR_X = 300, VR_V = 301, VR_A_BODY = 302, VR_F_SPRING = 303, VR_F_FRICTION = 304,
  VR_F_BASE = 305, VR_E_DISSIPATED = 306, VR_X_MAX = 307, VR_X_MIN = 308,
  VR_A_BODY_PEAK = 309, VR_STUCK = 310
};
static const fmi2ValueReference OUTPUTS[] = {VR_X, VR_V, VR_A_BODY, VR_F_SPRING, VR_F_FRICTION,
                                             VR_F_BASE, VR_E_DISSIPATED, VR_X_MAX, VR_X_MIN,
                                             VR_A_BODY_PEAK};
#define N_OUTPUTS (sizeof OUTPUTS / sizeof OUTPUTS[0])
static const char *const OUTPUT_NAMES[N_OUTPUTS] = {
    "x", "v", "a_body", "F_spring", "F_friction", "F_base", "E_dissipated", "x_max", "x_min",
    "a_body_peak"};

static const char *guid;

/* ---- Logger: keeps everything the FMU said, for the checks ---- */
static char log_text[1 << 16];
static size_t log_len;

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
  char line[2048];
  va_list args;
  (void)env;
  (void)status;
  (void)category;
  va_start(args, message);
  vsnprintf(line, sizeof line, message, args);
  va_end(args);
  if (log_len + strlen(line) + strlen(instance ? instance : "") + 4 < sizeof log_text) {
    log_len += (size_t)sprintf(log_text + log_len, "[%s] %s\n", instance ? instance : "", line);
  }
}
static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static void clear_log(void) {
  log_len = 0;
  log_text[0] = '\0';
}
static int logged(const char *words) { return strstr(log_text, words) != NULL; }

static void load(const char *path) {
  Library lib = open_library(path);
  if (!lib) {
#ifdef _WIN32
    fprintf(stderr, "cannot load %s (error %lu)\n", path, (unsigned long)GetLastError());
#else
    fprintf(stderr, "cannot load %s: %s\n", path, dlerror());
#endif
    exit(2);
  }
#define LOAD(f)                                                            \
  do {                                                                     \
    *(void **)&fmi.f = symbol(lib, "fmi2" #f);                             \
    if (!fmi.f) {                                                          \
      fprintf(stderr, "%s does not export fmi2" #f "\n", path);            \
      exit(2);                                                             \
    }                                                                      \
  } while (0)
  LOAD(GetVersion); LOAD(GetTypesPlatform); LOAD(Instantiate); LOAD(FreeInstance);
  LOAD(SetupExperiment); LOAD(EnterInitializationMode); LOAD(ExitInitializationMode);
  LOAD(Terminate); LOAD(Reset); LOAD(GetReal); LOAD(SetReal); LOAD(GetInteger);
  LOAD(SetInteger); LOAD(GetBoolean); LOAD(GetFMUstate); LOAD(SetFMUstate);
  LOAD(FreeFMUstate); LOAD(SerializedFMUstateSize); LOAD(SerializeFMUstate);
  LOAD(DeSerializeFMUstate); LOAD(GetDirectionalDerivative); LOAD(DoStep);
#undef LOAD
}

static fmi2Component instantiate(const char *name) {
  fmi2Component c = fmi.Instantiate(name, fmi2CoSimulation, guid, NULL, &callbacks, fmi2False,
                                    fmi2False);
  if (!c) {
    fprintf(stderr, "fmi2Instantiate(%s) failed:\n%s", name, log_text);
    exit(2);
  }
  return c;
}

static uint64_t bits(double v) {
  uint64_t b;
  memcpy(&b, &v, sizeof b);
  return b;
}
static void print_value(const char *name, double v) {
  printf("%s %016llx %.17e\n", name, (unsigned long long)bits(v), v);
}

/* FNV-1a over the bits of a value: a fingerprint of a whole trajectory. */
static uint64_t fnv1a(uint64_t h, double v) {
  uint64_t b = bits(v);
  for (int i = 0; i < 8; i++) {
    h ^= (b >> (8 * i)) & 0xff;
    h *= 0x100000001b3ULL;
  }
  return h;
}

static fmi2Status get(fmi2Component c, fmi2ValueReference vr, double *v) {
  return fmi.GetReal(c, &vr, 1, v);
}
static fmi2Status set(fmi2Component c, fmi2ValueReference vr, double v) {
  return fmi.SetReal(c, &vr, 1, &v);
}
static void must(fmi2Status s, const char *what) {
  if (s != fmi2OK) {
    fprintf(stderr, "%s returned status %d:\n%s", what, (int)s, log_text);
    exit(2);
  }
}
static void initialize(fmi2Component c, double stop) {
  must(fmi.SetupExperiment(c, fmi2True, 1e-8, 0.0, fmi2True, stop), "fmi2SetupExperiment");
  must(fmi.EnterInitializationMode(c), "fmi2EnterInitializationMode");
  must(fmi.ExitInitializationMode(c), "fmi2ExitInitializationMode");
}

static fmi2Component in_initialization_mode(const char *name) {
  fmi2Component c = instantiate(name);
  must(fmi.SetupExperiment(c, fmi2True, 1e-8, 0.0, fmi2False, 0.0), "fmi2SetupExperiment");
  must(fmi.EnterInitializationMode(c), "fmi2EnterInitializationMode");
  return c;
}

/* ---- The runs ---- */

/* Base acceleration of the base-excited case (m/s2, + down): an upward half-sine
 * shock of 20 g peak and 20 ms, then nothing. */
#define PULSE_PEAK 196.4
#define PULSE_LENGTH 0.02
static double half_sine(double t) {
  return (t >= 0.0 && t < PULSE_LENGTH) ? -PULSE_PEAK * sin(3.14159265358979323846 * t / PULSE_LENGTH)
                                        : 0.0;
}

/* 0..2 s in 1 ms steps, t_k = k h exactly as a master computes it. With `excited`,
 * the body starts at rest and a_base is the half-sine at the middle of each step. */
static int run(int excited) {
  const double h = 1e-3, stop = 2.0;
  const int n = 2000;
  double y[N_OUTPUTS], f_base_peak = 0.0;
  uint64_t trajectory = 0xcbf29ce484222325ULL;
  fmi2Component c = instantiate(excited ? "base" : "default");
  if (excited) must(set(c, VR_V_START, 0.0), "fmi2SetReal(v_start)");
  initialize(c, stop);
  for (int k = 0; k < n; k++) {
    double t = k * h;
    if (excited) must(set(c, VR_A_BASE, half_sine(t + 0.5 * h)), "fmi2SetReal(a_base)");
    must(fmi.DoStep(c, t, h, fmi2True), "fmi2DoStep");
    must(fmi.GetReal(c, OUTPUTS, N_OUTPUTS, y), "fmi2GetReal");
    for (size_t i = 0; i < N_OUTPUTS; i++) trajectory = fnv1a(trajectory, y[i]);
    if (fabs(y[5]) > f_base_peak) f_base_peak = fabs(y[5]);
  }
  fmi2Boolean stuck;
  fmi2ValueReference vr_stuck = VR_STUCK;
  must(fmi.GetBoolean(c, &vr_stuck, 1, &stuck), "fmi2GetBoolean");
  printf("case %s\n", excited ? "base" : "default");
  print_value("t", n * h);
  for (size_t i = 0; i < N_OUTPUTS; i++) print_value(OUTPUT_NAMES[i], y[i]);
  print_value("F_base_peak", f_base_peak);
  printf("stuck %d\n", stuck ? 1 : 0);
  printf("trajectory_fnv1a %016llx\n", (unsigned long long)trajectory);
  must(fmi.Terminate(c), "fmi2Terminate");
  fmi.FreeInstance(c);
  return 0;
}

/* ---- The checks (each named after what it proves, as in tests/fmi_robustness.rs) ---- */

static int n_ok, n_failed;
static void verdict(const char *name, int passed, const char *why) {
  if (passed) {
    printf("ok %s\n", name);
    n_ok++;
  } else {
    printf("FAIL %s: %s\nlog:\n%s", name, why, log_text);
    n_failed++;
  }
}
#define CHECK(name, cond) verdict(name, (cond), #cond)

static void outputs(fmi2Component c, double *y) { fmi.GetReal(c, OUTPUTS, N_OUTPUTS, y); }
static int same_bits(const double *a, const double *b, size_t n) {
  for (size_t i = 0; i < n; i++)
    if (bits(a[i]) != bits(b[i])) return 0;
  return 1;
}
static int steps(fmi2Component c, double t0, int n) {
  for (int k = 0; k < n; k++)
    if (fmi.DoStep(c, t0 + k * 1e-3, 1e-3, fmi2True) != fmi2OK) return 0;
  return 1;
}

static void checks(void) {
  fmi2Component c;
  double y[N_OUTPUTS], z[N_OUTPUTS], v;

  CHECK("version_and_types_platform",
        strcmp(fmi.GetVersion(), "2.0") == 0 && strcmp(fmi.GetTypesPlatform(), "default") == 0);

  clear_log();
  c = fmi.Instantiate("wrong_guid", fmi2CoSimulation, "{00000000-0000-0000-0000-000000000000}",
                      NULL, &callbacks, fmi2False, fmi2False);
  CHECK("wrong_guid_is_refused_and_named",
        c == NULL && logged("wrong GUID \"{00000000-0000-0000-0000-000000000000}\"") &&
            logged(guid));

  clear_log();
  c = fmi.Instantiate("", fmi2CoSimulation, guid, NULL, &callbacks, fmi2False, fmi2False);
  CHECK("empty_instance_name_is_refused_and_named",
        c == NULL && logged("fmi2Instantiate: instanceName is NULL or empty"));

  clear_log();
  c = instantiate("sequence");
  CHECK("do_step_before_initialization_is_an_illegal_call",
        fmi.DoStep(c, 0.0, 1e-3, fmi2True) == fmi2Error &&
            logged("fmi2DoStep: illegal call in state instantiated"));
  fmi.FreeInstance(c);

  clear_log();
  c = instantiate("init_twice");
  must(fmi.SetupExperiment(c, fmi2True, 1e-8, 0.0, fmi2False, 0.0), "fmi2SetupExperiment");
  must(fmi.EnterInitializationMode(c), "fmi2EnterInitializationMode");
  CHECK("enter_initialization_twice_is_an_illegal_call",
        fmi.EnterInitializationMode(c) == fmi2Error &&
            logged("fmi2EnterInitializationMode: illegal call in state initializationMode"));
  fmi.FreeInstance(c);

  clear_log();
  {
    /* In initialization mode, where getting and setting are both allowed; a fresh
     * instance for each call, as a refusal puts the instance in the error state. */
    fmi2ValueReference bad = 12345;
    fmi2Integer i = 1;
    double one = 1.0;
    c = in_initialization_mode("unknown_vr_get");
    int get_refused = fmi.GetReal(c, &bad, 1, &v) == fmi2Error &&
                      logged("fmi2GetReal: unknown value reference 12345");
    fmi.FreeInstance(c);
    c = in_initialization_mode("unknown_vr_set");
    int set_refused = fmi.SetReal(c, &bad, 1, &one) == fmi2Error &&
                      logged("fmi2SetReal: unknown value reference 12345");
    fmi.FreeInstance(c);
    c = in_initialization_mode("unknown_vr_int");
    int int_refused = fmi.SetInteger(c, &bad, 1, &i) == fmi2Error &&
                      logged("fmi2SetInteger: unknown value reference 12345");
    fmi.FreeInstance(c);
    CHECK("unknown_value_references_are_errors_naming_them",
          get_refused && set_refused && int_refused);
  }

  clear_log();
  c = instantiate("bad_parameter");
  must(set(c, VR_M, -1.0), "fmi2SetReal(m)");
  must(fmi.SetupExperiment(c, fmi2True, 1e-8, 0.0, fmi2False, 0.0), "fmi2SetupExperiment");
  must(fmi.EnterInitializationMode(c), "fmi2EnterInitializationMode");
  CHECK("invalid_parameter_is_refused_at_exit_initialization",
        fmi.ExitInitializationMode(c) == fmi2Error && logged("parameter m = -1"));
  fmi.FreeInstance(c);

  clear_log();
  c = instantiate("nan_input");
  initialize(c, 2.0);
  steps(c, 0.0, 50);
  outputs(c, y);
  {
    int refused = 1;
    const double bad[3] = {NAN, INFINITY, -INFINITY};
    for (int i = 0; i < 3; i++) {
      fmi2FMUstate saved = NULL;
      must(fmi.GetFMUstate(c, &saved), "fmi2GetFMUstate");
      refused = refused && set(c, VR_A_BASE, bad[i]) == fmi2Error;
      outputs(c, z);
      refused = refused && same_bits(y, z, N_OUTPUTS);
      refused = refused && get(c, VR_A_BASE, &v) == fmi2OK && v == 0.0;
      must(fmi.SetFMUstate(c, saved), "fmi2SetFMUstate");
      fmi.FreeFMUstate(c, &saved);
    }
    CHECK("non_finite_base_acceleration_is_refused_and_the_state_kept",
          refused && logged("fmi2SetReal: a_base = NaN is refused") &&
              logged("a_base = inf is refused") && logged("a_base = -inf is refused"));
  }
  fmi.FreeInstance(c);

  clear_log();
  c = instantiate("fixed");
  initialize(c, 2.0);
  steps(c, 0.0, 1);
  CHECK("fixed_parameters_cannot_be_set_after_initialization",
        set(c, VR_M, 100.0) == fmi2Error &&
            logged("fmi2SetReal: variable m is a fixed parameter") && get(c, VR_M, &v) == fmi2OK &&
            v == 142.85);
  fmi.FreeInstance(c);

  clear_log();
  c = instantiate("step_size");
  initialize(c, 2.0);
  CHECK("zero_negative_or_nan_step_sizes_are_errors",
        fmi.DoStep(c, 0.0, 0.0, fmi2True) == fmi2Error &&
            logged("communicationStepSize = 0 must be positive") &&
            fmi.Reset(c) == fmi2OK && (initialize(c, 2.0), 1) &&
            fmi.DoStep(c, 0.0, -1e-3, fmi2True) == fmi2Error &&
            logged("communicationStepSize = -0.001 must be positive") &&
            fmi.Reset(c) == fmi2OK && (initialize(c, 2.0), 1) &&
            fmi.DoStep(c, 0.0, NAN, fmi2True) == fmi2Error &&
            logged("communicationStepSize = NaN must be positive") &&
            get(c, VR_X, &v) == fmi2OK && v == 0.0);
  fmi.FreeInstance(c);

  clear_log();
  c = instantiate("time_match");
  initialize(c, 2.0);
  steps(c, 0.0, 100);
  {
    fmi2FMUstate saved = NULL;
    must(fmi.GetFMUstate(c, &saved), "fmi2GetFMUstate");
    int refused = fmi.DoStep(c, 0.5, 1e-3, fmi2True) == fmi2Error &&
                  logged("fmi2DoStep: expected currentCommunicationPoint = 0.1") &&
                  logged("but was 0.5");
    int locked = fmi.DoStep(c, 0.1, 1e-3, fmi2True) == fmi2Error &&
                 logged("fmi2DoStep: illegal call in state error");
    int recovered = fmi.SetFMUstate(c, saved) == fmi2OK &&
                    fmi.DoStep(c, 0.1, 1e-3, fmi2True) == fmi2OK;
    CHECK("wrong_communication_point_is_an_error_and_a_saved_state_recovers",
          refused && locked && recovered);
    fmi.FreeFMUstate(c, &saved);
  }
  fmi.FreeInstance(c);

  clear_log();
  c = instantiate("unsupported");
  initialize(c, 2.0);
  {
    /* Sliding (the default impact at t = 0): F_base = R + s f + c_v v does not depend
       on a_base, so dF_base/da_base = 0 exactly; in Co-Simulation the state x is not
       a known, and asking for it is an error that names it. */
    fmi2ValueReference u = VR_F_BASE, k = VR_A_BASE, x = VR_X;
    double dv = 1.0, out = 1.0;
    int sliding = fmi.GetDirectionalDerivative(c, &u, 1, &k, 1, &dv, &out) == fmi2OK &&
                  out == 0.0;
    int refused = fmi.GetDirectionalDerivative(c, &u, 1, &x, 1, &dv, &out) == fmi2Error &&
                  logged("fmi2GetDirectionalDerivative: x is not a known");
    CHECK("directional_derivative_of_the_interface_and_a_refused_known", sliding && refused);
  }
  fmi.FreeInstance(c);

  clear_log();
  c = instantiate("states");
  initialize(c, 2.0);
  {
    fmi2FMUstate state = NULL, copy = NULL, bad = NULL;
    double first[N_OUTPUTS], again[N_OUTPUTS], third[N_OUTPUTS];
    size_t size = 0;
    int ok = steps(c, 0.0, 300);
    ok = ok && fmi.GetFMUstate(c, &state) == fmi2OK;
    ok = ok && fmi.SerializedFMUstateSize(c, state, &size) == fmi2OK && size > 48;
    fmi2Byte *bytes = malloc(size);
    ok = ok && bytes && fmi.SerializeFMUstate(c, state, bytes, size) == fmi2OK;
    ok = ok && steps(c, 0.3, 300);
    outputs(c, first);
    ok = ok && fmi.SetFMUstate(c, state) == fmi2OK && steps(c, 0.3, 300);
    outputs(c, again);
    ok = ok && fmi.DeSerializeFMUstate(c, bytes, size, &copy) == fmi2OK &&
         fmi.SetFMUstate(c, copy) == fmi2OK && steps(c, 0.3, 300);
    outputs(c, third);
    CHECK("get_set_and_serialized_states_continue_bit_identically",
          ok && same_bits(first, again, N_OUTPUTS) && same_bits(first, third, N_OUTPUTS));

    clear_log();
    bytes[40] ^= (fmi2Byte)0xff;
    int corrupted = fmi.DeSerializeFMUstate(c, bytes, size, &bad) == fmi2Error && bad == NULL &&
                    logged("corrupted (checksum mismatch)");
    bytes[40] ^= (fmi2Byte)0xff;
    fmi.Reset(c);
    int truncated = fmi.DeSerializeFMUstate(c, bytes, 10, &bad) == fmi2Error && bad == NULL &&
                    logged("10 bytes is too short");
    CHECK("corrupted_or_truncated_state_bytes_are_refused", corrupted && truncated);
    fmi.FreeFMUstate(c, &state);
    fmi.FreeFMUstate(c, &copy);
    free(bytes);
  }
  fmi.FreeInstance(c);

  clear_log();
  {
    /* Two instances stepped alternately give what one alone gives. */
    fmi2Component a = instantiate("twin_a"), b = instantiate("twin_b");
    initialize(a, 2.0);
    must(set(b, VR_B0, 1000.0), "fmi2SetReal(b0)");
    initialize(b, 2.0);
    int ok = 1;
    for (int k = 0; k < 500 && ok; k++) {
      ok = fmi.DoStep(a, k * 1e-3, 1e-3, fmi2True) == fmi2OK &&
           fmi.DoStep(b, k * 1e-3, 1e-3, fmi2True) == fmi2OK;
    }
    outputs(a, y);
    fmi2Component alone = instantiate("alone");
    initialize(alone, 2.0);
    ok = ok && steps(alone, 0.0, 500);
    outputs(alone, z);
    CHECK("instances_are_independent", ok && same_bits(y, z, N_OUTPUTS));
    fmi.FreeInstance(a);
    fmi.FreeInstance(b);
    fmi.FreeInstance(alone);
  }

  clear_log();
  CHECK("null_component_is_refused",
        fmi.DoStep(NULL, 0.0, 1e-3, fmi2True) == fmi2Error && get(NULL, VR_X, &v) == fmi2Error);

  printf("checks: %d ok, %d failing\n", n_ok, n_failed);
}

int main(int argc, char **argv) {
  if (argc != 4) {
    fprintf(stderr, "usage: %s LIBRARY GUID default|base|checks\n", argv[0]);
    return 2;
  }
  guid = argv[2];
  load(argv[1]);
  if (strcmp(argv[3], "default") == 0) return run(0);
  if (strcmp(argv[3], "base") == 0) return run(1);
  if (strcmp(argv[3], "checks") == 0) {
    checks();
    return n_failed == 0 ? 0 : 1;
  }
  fprintf(stderr, "unknown command %s\n", argv[3]);
  return 2;
}
