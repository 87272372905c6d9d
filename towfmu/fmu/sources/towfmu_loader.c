/* towfmu's FMU binary for Linux: makes sure a Python is in the process, then hands
 * every FMI 2.0 call to the FMU's Python wrapper (<id>_pythonfmu.so, towfmu's C wrapper
 * built for CPython's stable ABI, or PythonFMU's own).
 *
 * The wrapper does not link libpython: it uses the Python symbols of the process it is
 * loaded into, so a host that is not Python (the ecos command line, fmuCheck, a C
 * container) would crash in it. towfmu's build renames the wrapper <id>_pythonfmu.so and
 * puts this library in its place.
 *
 * fmi2Instantiate, the first time:
 *  - in a Python host (python, fmpy, libcosimpy, ecospy) the interpreter is already in
 *    the global symbol scope and is used if it is CPython 3.10 or later;
 *  - otherwise a libpython3 >= 3.10 is loaded RTLD_GLOBAL (the extension modules Python
 *    imports later, math, _ctypes, ..., must see its symbols): the building interpreter's
 *    first, then the system's by soname (the ldconfig cache, LD_LIBRARY_PATH), then the
 *    usual library folders; a candidate whose home (the prefix it lives in) lacks its
 *    standard library is passed over. If none loads, the message lists what was tried.
 *  - before Python is initialised, the home it will use is checked: PYTHONHOME if set,
 *    else the prefix of the libpython loaded (set with Py_SetPythonHome, so that it does
 *    not follow the first python3 on PATH), must hold that Python's standard library
 *    (lib/python3.X/os.py and encodings/). A wrong PYTHONHOME would otherwise end the
 *    host in "Fatal Python error: init_fs_encoding";
 *  - then <id>_pythonfmu.so is loaded and its functions looked up.
 * If any of that fails, fmi2Instantiate logs one line saying what is wrong and how to fix
 * it, and returns NULL. No path of this file ends the host process.
 *
 * The building interpreter is named in resources/towfmu_python.txt (TOWFMU_PYTHON_FILE). Built with zig
 * for glibc 2.17 (towfmu.fmu.toolchain), or with this machine's cc and TOWFMU_PIN_GLIBC: the
 * libc functions that moved (dlopen, pthread_once, ...) pinned to their old versions.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <limits.h>
#include <pthread.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <stdarg.h>
#include <wchar.h>

#ifdef TOWFMU_PIN_GLIBC
__asm__(".symver dlopen,dlopen@GLIBC_2.2.5");
__asm__(".symver dlsym,dlsym@GLIBC_2.2.5");
__asm__(".symver dladdr,dladdr@GLIBC_2.2.5");
__asm__(".symver dlerror,dlerror@GLIBC_2.2.5");
__asm__(".symver dlclose,dlclose@GLIBC_2.2.5");
__asm__(".symver pthread_once,pthread_once@GLIBC_2.2.5");
#endif

#define TOWFMU_SUFFIX "_pythonfmu.so"
/* The building interpreter's libpython and home (sys.base_prefix), two lines "libpython=..." and
 * "home=...", in the FMU's resources folder: the binary itself carries no path of the build machine. */
#define TOWFMU_PYTHON_FILE "/../../resources/towfmu_python.txt"
#define TOWFMU_MIN_MINOR 10 /* CPython 3.10: the stable ABI the wrapper is built for */
#define TOWFMU_MAX_MINOR 19

/* FMI 2.0 types (fmi2TypesPlatform.h, fmi2FunctionTypes.h). */
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Byte;
typedef const char *fmi2String;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;
typedef struct {
    void (*logger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#define EXPORT __attribute__((visibility("default")))

/* Every function PythonFMU's binary exports, but fmi2GetTypesPlatform and fmi2GetVersion. */
#define TOWFMU_FUNCTIONS(X)                                                                                    \
    X(fmi2SetDebugLogging, (fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]), (c, on, n, cat)) \
    X(fmi2SetupExperiment, (fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0, fmi2Boolean sd, fmi2Real t1), \
      (c, td, tol, t0, sd, t1))                                                                                \
    X(fmi2EnterInitializationMode, (fmi2Component c), (c))                                                     \
    X(fmi2ExitInitializationMode, (fmi2Component c), (c))                                                      \
    X(fmi2Terminate, (fmi2Component c), (c))                                                                   \
    X(fmi2Reset, (fmi2Component c), (c))                                                                       \
    X(fmi2GetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]), (c, vr, n, v))    \
    X(fmi2GetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]), (c, vr, n, v)) \
    X(fmi2GetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]), (c, vr, n, v)) \
    X(fmi2GetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]), (c, vr, n, v)) \
    X(fmi2SetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]), (c, vr, n, v)) \
    X(fmi2SetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]),       \
      (c, vr, n, v))                                                                                           \
    X(fmi2SetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]),       \
      (c, vr, n, v))                                                                                           \
    X(fmi2SetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]),         \
      (c, vr, n, v))                                                                                           \
    X(fmi2GetFMUstate, (fmi2Component c, fmi2FMUstate * s), (c, s))                                            \
    X(fmi2SetFMUstate, (fmi2Component c, fmi2FMUstate s), (c, s))                                              \
    X(fmi2FreeFMUstate, (fmi2Component c, fmi2FMUstate * s), (c, s))                                          \
    X(fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate s, size_t * n), (c, s, n))                   \
    X(fmi2SerializeFMUstate, (fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n), (c, s, b, n))          \
    X(fmi2DeSerializeFMUstate, (fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate * s), (c, b, n, s)) \
    X(fmi2GetDirectionalDerivative,                                                                            \
      (fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[], size_t nz,      \
       const fmi2Real dv[], fmi2Real dz[]),                                                                    \
      (c, u, nu, z, nz, dv, dz))                                                                               \
    X(fmi2SetRealInputDerivatives,                                                                             \
      (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], const fmi2Real v[]),   \
      (c, vr, n, o, v))                                                                                        \
    X(fmi2GetRealOutputDerivatives,                                                                            \
      (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], fmi2Real v[]),         \
      (c, vr, n, o, v))                                                                                        \
    X(fmi2DoStep, (fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noset), (c, t, h, noset))              \
    X(fmi2CancelStep, (fmi2Component c), (c))                                                                  \
    X(fmi2GetStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Status * v), (c, k, v))                    \
    X(fmi2GetRealStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Real * v), (c, k, v))                  \
    X(fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Integer * v), (c, k, v))            \
    X(fmi2GetBooleanStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Boolean * v), (c, k, v))            \
    X(fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind k, fmi2String * v), (c, k, v))

typedef fmi2Component (*instantiate_t)(fmi2String, fmi2Type, fmi2String, fmi2String, const fmi2CallbackFunctions *,
                                       fmi2Boolean, fmi2Boolean);
typedef void (*free_instance_t)(fmi2Component);

#define DECLARE_POINTER(name, params, args) static fmi2Status(*real_##name) params;
TOWFMU_FUNCTIONS(DECLARE_POINTER)
static instantiate_t real_fmi2Instantiate;
static free_instance_t real_fmi2FreeInstance;

static pthread_once_t load_once = PTHREAD_ONCE_INIT;
static void *pythonfmu_binary;
static char load_error[2048];

static void fail(const char *format, ...) __attribute__((format(printf, 1, 2)));

static void fail(const char *format, ...)
{
    va_list args;
    va_start(args, format);
    int n = snprintf(load_error, sizeof load_error, "towfmu: ");
    vsnprintf(load_error + n, sizeof load_error - (size_t)n, format, args);
    va_end(args);
    for (char *p = load_error; *p; ++p) {
        if (*p == '%') *p = '?'; /* the message goes to the host's logger as a format string */
        if (*p == '\n') *p = ' '; /* one line */
    }
}

/* Appends to a bounded text buffer. */
static void append(char *buffer, size_t size, const char *text)
{
    size_t n = strlen(buffer);
    if (n + 1 < size) snprintf(buffer + n, size - n, "%s", text);
}

/* "3.11.7 (main, ...)" -> minor 11 (major must be 3); -1 if not a CPython 3 version. */
static int python_minor(const char *version)
{
    if (version == NULL || version[0] != '3' || version[1] != '.') return -1;
    return atoi(version + 2);
}

static int has_stdlib(const char *home, int minor)
{
    char path[PATH_MAX];
    snprintf(path, sizeof path, "%s/lib/python3.%d/os.py", home, minor);
    if (access(path, R_OK) != 0) return 0;
    snprintf(path, sizeof path, "%s/lib/python3.%d/encodings/__init__.py", home, minor);
    return access(path, R_OK) == 0;
}

/* The prefix of a libpython at path: its folder less /lib, /lib64 or /lib/<multiarch>. */
static void prefix_of(const char *path, char *prefix, size_t size)
{
    char real[PATH_MAX];
    if (realpath(path, real) == NULL) snprintf(real, sizeof real, "%s", path);
    char *slash = strrchr(real, '/');
    if (slash != NULL) *slash = '\0';
    for (int i = 0; i < 2; ++i) { /* /usr/lib/x86_64-linux-gnu -> /usr */
        slash = strrchr(real, '/');
        if (slash == NULL) break;
        if (strcmp(slash, "/lib") == 0 || strcmp(slash, "/lib64") == 0) {
            *slash = '\0';
            break;
        }
        if (i == 0 && strchr(slash, '-') != NULL) *slash = '\0'; /* a multiarch folder */
        else break;
    }
    snprintf(prefix, size, "%s", real[0] ? real : "/");
}

static char building_python[PATH_MAX]; /* from resources/towfmu_python.txt ("" if none) */
static char building_home[PATH_MAX];

/* Reads resources/towfmu_python.txt beside the FMU's binaries folder (binary: this library's path). */
static void read_building_python(const char *binary)
{
    char path[PATH_MAX];
    snprintf(path, sizeof path, "%s", binary);
    char *slash = strrchr(path, '/');
    if (slash == NULL) return;
    *slash = '\0';
    append(path, sizeof path, TOWFMU_PYTHON_FILE);
    FILE *file = fopen(path, "r");
    if (file == NULL) return;
    char line[PATH_MAX + 16];
    while (fgets(line, sizeof line, file) != NULL) {
        line[strcspn(line, "\r\n")] = '\0';
        if (strncmp(line, "libpython=", 10) == 0) snprintf(building_python, sizeof building_python, "%s", line + 10);
        if (strncmp(line, "home=", 5) == 0) snprintf(building_home, sizeof building_home, "%s", line + 5);
    }
    fclose(file);
}

/* One candidate libpython: 0 and *handle, *minor, home filled if it loads, is >= 3.10 and its
 * home holds its standard library; else -1 with why appended to tried. */
static int try_python(const char *name, void **handle, int *minor, char *home, size_t home_size, char *tried,
                      size_t tried_size)
{
    void *python = dlopen(name, RTLD_NOW | RTLD_GLOBAL);
    char line[PATH_MAX + 200];
    if (python == NULL) {
        const char *why = dlerror();
        int missing = why != NULL && strstr(why, "No such file") != NULL;
        snprintf(line, sizeof line, "%s%s (%s)", tried[0] ? ", " : "", name, missing ? "not found" : why);
        append(tried, tried_size, line);
        return -1;
    }
    const char *(*get_version)(void) = (const char *(*)(void))dlsym(python, "Py_GetVersion");
    int m = get_version != NULL ? python_minor(get_version()) : -1;
    Dl_info info;
    const char *file = (get_version != NULL && dladdr((void *)get_version, &info) != 0 && info.dli_fname)
                           ? info.dli_fname
                           : name;
    if (m < TOWFMU_MIN_MINOR) {
        snprintf(line, sizeof line, "%s%s (not CPython >= 3.10)", tried[0] ? ", " : "", file);
        append(tried, tried_size, line);
        dlclose(python);
        return -1;
    }
    if (strcmp(name, building_python) == 0 && building_home[0] && has_stdlib(building_home, m)) {
        snprintf(home, home_size, "%s", building_home);
    } else {
        prefix_of(file, home, home_size);
    }
    if (!has_stdlib(home, m)) {
        snprintf(line, sizeof line, "%s%s (no standard library under %s/lib/python3.%d)", tried[0] ? ", " : "", file,
                 home, m);
        append(tried, tried_size, line);
        dlclose(python);
        return -1;
    }
    *handle = python;
    *minor = m;
    return 0;
}

#ifndef TOWFMU_BUILDING_PYTHON_ONLY /* (a test's variant: as on a machine with no other Python) */
static const char *const LIBRARY_FOLDERS[] = {"/usr/local/lib", "/usr/lib/x86_64-linux-gnu", "/usr/lib64", "/usr/lib",
                                              NULL};
#define TOWFMU_MIN_SONAME TOWFMU_MIN_MINOR
#else
static const char *const LIBRARY_FOLDERS[] = {NULL};
#define TOWFMU_MIN_SONAME (TOWFMU_MAX_MINOR + 1)
#endif

/* Python in the global scope: the host's, or a libpython3 >= 3.10 loaded here. 0 on success. */
static int ensure_python(const char *binary)
{
    void *main_program = dlopen(NULL, RTLD_NOW);
    int (*running)(void) = main_program != NULL ? (int (*)(void))dlsym(main_program, "Py_IsInitialized") : NULL;
    void *python = NULL;
    int minor = -1;
    char home[PATH_MAX] = "";
    char tried[1400] = "";
    char name[PATH_MAX];
    read_building_python(binary);
    int found = 0;
    if (running != NULL) { /* a Python host, libpython preloaded, or loaded by another FMU's loader */
        const char *(*get_version)(void) = (const char *(*)(void))dlsym(main_program, "Py_GetVersion");
        const char *version = get_version != NULL ? get_version() : "";
        minor = python_minor(version);
        if (minor < TOWFMU_MIN_MINOR) {
            fail("this FMU needs CPython 3.10 or later; the Python in this process is %.20s: run it in a newer Python",
                 version);
            return -1;
        }
        if (running()) return 0; /* the host's interpreter (or another FMU's), running: used as it is */
        /* In the process but not started: the wrapper will start it; its home is checked first. */
        Dl_info info;
        const char *file = dladdr((void *)get_version, &info) != 0 && info.dli_fname ? info.dli_fname : "";
        if (strcmp(file, building_python) == 0 && building_home[0] && has_stdlib(building_home, minor)) {
            snprintf(home, sizeof home, "%s", building_home);
        } else {
            prefix_of(file, home, sizeof home);
        }
        python = main_program;
        found = 1;
    }
    if (!found) {
        found = building_python[0] != '\0' &&
                try_python(building_python, &python, &minor, home, sizeof home, tried, sizeof tried) == 0;
    }
    for (int m = TOWFMU_MAX_MINOR; !found && m >= TOWFMU_MIN_SONAME; --m) { /* by soname: the ldconfig cache */
        snprintf(name, sizeof name, "libpython3.%d.so.1.0", m);
        found = try_python(name, &python, &minor, home, sizeof home, tried, sizeof tried) == 0;
    }
    for (const char *const *folder = LIBRARY_FOLDERS; !found && *folder != NULL; ++folder) {
        for (int m = TOWFMU_MAX_MINOR; !found && m >= TOWFMU_MIN_MINOR; --m) {
            snprintf(name, sizeof name, "%s/libpython3.%d.so.1.0", *folder, m);
            if (access(name, R_OK) != 0) continue; /* not there: not worth a line */
            found = try_python(name, &python, &minor, home, sizeof home, tried, sizeof tried) == 0;
        }
    }
    if (!found) {
        fail("this FMU runs its model in CPython >= 3.10 and found no usable libpython3.X.so.1.0; tried %s. "
             "Install a shared CPython 3.10 or later (Debian: apt-get install libpython3.11) or put its lib folder "
             "on LD_LIBRARY_PATH",
             tried);
        return -1;
    }
    int (*is_initialized)(void) = (int (*)(void))dlsym(python, "Py_IsInitialized");
    if (is_initialized != NULL && is_initialized()) return 0; /* another FMU started it */
    if (!has_stdlib(home, minor) && (getenv("PYTHONHOME") == NULL || getenv("PYTHONHOME")[0] == '\0')) {
        fail("the Python in this process (3.%d) has no standard library under %.300s/lib/python3.%d: set "
             "PYTHONHOME to its prefix",
             minor, home, minor);
        return -1;
    }
    const char *user_home = getenv("PYTHONHOME");
    if (user_home != NULL && user_home[0] != '\0') {
        char prefix[PATH_MAX];
        snprintf(prefix, sizeof prefix, "%s", user_home);
        char *colon = strchr(prefix, ':'); /* PYTHONHOME=prefix:exec_prefix */
        if (colon != NULL) *colon = '\0';
        if (!has_stdlib(prefix, minor)) {
            fail("PYTHONHOME=%.300s holds no standard library of Python 3.%d (no %.300s/lib/python3.%d/os.py or "
                 "encodings/): unset PYTHONHOME, or set it to that Python's prefix %.300s",
                 user_home, minor, prefix, minor, home);
            return -1;
        }
        return 0; /* the user's PYTHONHOME, checked */
    }
    /* Deprecated since Python 3.11 but still honoured by Py_InitializeEx(), which the wrapper calls. */
    void (*set_home)(const wchar_t *) = (void (*)(const wchar_t *))dlsym(python, "Py_SetPythonHome");
    wchar_t *(*decode)(const char *, size_t *) = (wchar_t * (*)(const char *, size_t *)) dlsym(python, "Py_DecodeLocale");
    static wchar_t *home_w; /* kept: Python reads it at initialisation */
    if (set_home != NULL && decode != NULL && (home_w = decode(home, NULL)) != NULL) {
        set_home(home_w);
    } else if (setenv("PYTHONHOME", home, 0) != 0) {
        fail("cannot set the Python home %.300s", home);
        return -1;
    }
    return 0;
}

static void load(void)
{
    Dl_info info;
    if (dladdr((void *)&load, &info) == 0 || info.dli_fname == NULL) {
        fail("cannot find the FMU's binaries folder: %s", dlerror());
        return;
    }
    if (ensure_python(info.dli_fname) != 0) return;
    char path[4096];
    size_t n = strlen(info.dli_fname);
    if (n < 3 || n + sizeof TOWFMU_SUFFIX >= sizeof path || strcmp(info.dli_fname + n - 3, ".so") != 0) {
        fail("unexpected binary name: %s", info.dli_fname);
        return;
    }
    memcpy(path, info.dli_fname, n - 3);
    strcpy(path + n - 3, TOWFMU_SUFFIX);
    void *handle = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (handle == NULL) {
        fail("cannot load the FMU's Python wrapper: %s", dlerror());
        return;
    }
#define LOOK_UP(name, params, args) *(void **)&real_##name = dlsym(handle, #name);
    TOWFMU_FUNCTIONS(LOOK_UP)
    LOOK_UP(fmi2Instantiate, , )
    LOOK_UP(fmi2FreeInstance, , )
    if (real_fmi2Instantiate == NULL || real_fmi2FreeInstance == NULL || real_fmi2DoStep == NULL) {
        fail("the FMU's Python wrapper %s lacks the FMI 2.0 functions", path);
        return;
    }
    pythonfmu_binary = handle;
}

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }

EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                                     const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                     fmi2Boolean logging)
{
    pthread_once(&load_once, load);
    if (pythonfmu_binary == NULL) { /* one line, to stderr (some hosts drop FMU logs) and the host's logger */
        fprintf(stderr, "%s\n", load_error);
        if (functions != NULL && functions->logger != NULL) {
            functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError", load_error);
        }
        return NULL;
    }
    return real_fmi2Instantiate(name, type, guid, resources, functions, visible, logging);
}

EXPORT void fmi2FreeInstance(fmi2Component c)
{
    if (pythonfmu_binary != NULL) real_fmi2FreeInstance(c);
}

/* A component exists only after a successful fmi2Instantiate: the functions are loaded then. */
#define FORWARD(name, params, args)                                                                            \
    EXPORT fmi2Status name params                                                                              \
    {                                                                                                          \
        if (pythonfmu_binary == NULL || real_##name == NULL) return fmi2Error;                                 \
        return real_##name args;                                                                               \
    }
TOWFMU_FUNCTIONS(FORWARD)

/* The host unloads this library: unload PythonFMU's too, as the host would have. */
__attribute__((destructor)) static void unload(void)
{
    if (pythonfmu_binary != NULL) dlclose(pythonfmu_binary);
}
