/* towfmu's front of the whole-tow FMU (towfmu export-pair): fmu-manipulation-toolbox's container
 * runtime (its prebuilt binaries/linux64/container.so, renamed <id>_container.so) behind an FMI 2.0
 * layer of towfmu's own, which
 *  - refuses (fmi2Error, one log line) a doStep whose communicationStepSize is not a whole number of
 *    the container's internal steps (the model description's DefaultExperiment stepSize): the
 *    runtime would step to the last internal point before t + h and return the outputs from there;
 *  - passes the runtime's start-up notes ("FMUContainer 'V2.0'", "Solver configure....", "Container
 *    use PARALLEL mode ...") to the host as fmi2OK messages, not as the fmi2Error and fmi2Warning the
 *    runtime gives them;
 *  - says why, with fmi2Instantiate NULL, if the runtime cannot be loaded (it needs glibc 2.34).
 * Every other call goes to the runtime unchanged. The internal step is read from the runtime's
 * resources/container.txt (the line after "# Internal time step in seconds").
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef TOWFMU_PIN_GLIBC
__asm__(".symver dlopen,dlopen@GLIBC_2.2.5");
__asm__(".symver dlsym,dlsym@GLIBC_2.2.5");
__asm__(".symver dladdr,dladdr@GLIBC_2.2.5");
__asm__(".symver dlerror,dlerror@GLIBC_2.2.5");
__asm__(".symver pthread_once,pthread_once@GLIBC_2.2.5");
__asm__(".symver pthread_mutex_lock,pthread_mutex_lock@GLIBC_2.2.5");
__asm__(".symver pthread_mutex_unlock,pthread_mutex_unlock@GLIBC_2.2.5");
#endif

#define TOWFMU_SUFFIX "_container.so"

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
    X(fmi2CancelStep, (fmi2Component c), (c))                                                                  \
    X(fmi2GetStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Status * v), (c, k, v))                    \
    X(fmi2GetRealStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Real * v), (c, k, v))                  \
    X(fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Integer * v), (c, k, v))            \
    X(fmi2GetBooleanStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Boolean * v), (c, k, v))            \
    X(fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind k, fmi2String * v), (c, k, v))

typedef fmi2Component (*instantiate_t)(fmi2String, fmi2Type, fmi2String, fmi2String, const fmi2CallbackFunctions *,
                                       fmi2Boolean, fmi2Boolean);
typedef void (*free_instance_t)(fmi2Component);
typedef fmi2Status (*do_step_t)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);

#define DECLARE_POINTER(name, params, args) static fmi2Status(*real_##name) params;
TOWFMU_FUNCTIONS(DECLARE_POINTER)
static instantiate_t real_fmi2Instantiate;
static free_instance_t real_fmi2FreeInstance;
static do_step_t real_fmi2DoStep;

static pthread_once_t load_once = PTHREAD_ONCE_INIT;
static void *runtime;
static char load_error[1024];
static pthread_mutex_t instances_lock = PTHREAD_MUTEX_INITIALIZER;

/* One instance: the host's callbacks, ours (the filtering logger) and the internal step. */
typedef struct instance {
    fmi2CallbackFunctions host;
    fmi2CallbackFunctions ours;
    fmi2Component component;
    char name[256];
    double step;
    struct instance *next;
} instance;
static instance *instances;

static void load(void)
{
    Dl_info info;
    if (dladdr((void *)&load, &info) == 0 || info.dli_fname == NULL) {
        snprintf(load_error, sizeof load_error, "towfmu: cannot find the FMU's binaries folder");
        return;
    }
    char path[4096];
    size_t n = strlen(info.dli_fname);
    if (n < 3 || n + sizeof TOWFMU_SUFFIX >= sizeof path) {
        snprintf(load_error, sizeof load_error, "towfmu: unexpected binary name");
        return;
    }
    memcpy(path, info.dli_fname, n - 3);
    strcpy(path + n - 3, TOWFMU_SUFFIX);
    void *handle = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (handle == NULL) {
        snprintf(load_error, sizeof load_error,
                 "towfmu: cannot load the container runtime (fmu-manipulation-toolbox's, which needs glibc 2.34 or "
                 "later): %s; on an older Linux run the four FMUs through the .ssp instead",
                 dlerror());
        for (char *p = load_error; *p; ++p) {
            if (*p == '%') *p = '?';
        }
        return;
    }
#define LOOK_UP(name, params, args) *(void **)&real_##name = dlsym(handle, #name);
    TOWFMU_FUNCTIONS(LOOK_UP)
    LOOK_UP(fmi2Instantiate, , )
    LOOK_UP(fmi2FreeInstance, , )
    LOOK_UP(fmi2DoStep, , )
    if (real_fmi2Instantiate == NULL || real_fmi2FreeInstance == NULL || real_fmi2DoStep == NULL) {
        snprintf(load_error, sizeof load_error, "towfmu: the container runtime lacks the FMI 2.0 functions");
        return;
    }
    runtime = handle;
}

/* Notes the runtime gives as errors or warnings at start-up: information only. */
static const char *const NOTES[] = {"FMUContainer '", "Solver configure", "Container use ", NULL};

static void filtered_logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                            fmi2String message, ...)
{
    instance *in = (instance *)env;
    if (in == NULL || in->host.logger == NULL) return;
    char text[4096];
    va_list args;
    va_start(args, message);
    vsnprintf(text, sizeof text, message ? message : "", args);
    va_end(args);
    for (const char *const *note = NOTES; *note != NULL; ++note) {
        if (strncmp(text, *note, strlen(*note)) == 0 && status != fmi2OK) {
            status = fmi2OK;
            category = "Info";
        }
    }
    char escaped[8192];
    size_t j = 0;
    for (const char *p = text; *p && j + 2 < sizeof escaped; ++p) { /* the host reads a format string */
        escaped[j++] = *p;
        if (*p == '%') escaped[j++] = '%';
    }
    escaped[j] = '\0';
    in->host.logger(in->host.componentEnvironment, name, status, category, escaped);
}

/* The runtime's internal step, from <resources>/container.txt; 0 if not found. */
static double internal_step(fmi2String resources)
{
    if (resources == NULL) return 0.0;
    const char *path = resources;
    if (strncmp(path, "file://", 7) == 0) path += 7;
    if (strncmp(path, "localhost/", 10) == 0) path += 9;
    if (strncmp(path, "file:", 5) == 0) path += 5;
    char file[4096];
    size_t n = strlen(path);
    snprintf(file, sizeof file, "%s%scontainer.txt", path, n > 0 && path[n - 1] == '/' ? "" : "/");
    for (char *p = file; *p; ++p) { /* %20 and the like in a file URI */
        if (p[0] == '%' && p[1] && p[2]) {
            char hex[3] = {p[1], p[2], 0};
            *p = (char)strtol(hex, NULL, 16);
            memmove(p + 1, p + 3, strlen(p + 3) + 1);
        }
    }
    FILE *f = fopen(file, "r");
    if (f == NULL) return 0.0;
    char line[512];
    double step = 0.0;
    int next = 0;
    while (fgets(line, sizeof line, f) != NULL) {
        if (next) {
            step = strtod(line, NULL);
            break;
        }
        next = strncmp(line, "# Internal time step", 20) == 0;
    }
    fclose(f);
    return step;
}

static instance *find(fmi2Component c)
{
    pthread_mutex_lock(&instances_lock);
    instance *in = instances;
    while (in != NULL && in->component != c) in = in->next;
    pthread_mutex_unlock(&instances_lock);
    return in;
}

#define EXPORT __attribute__((visibility("default")))

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }

EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                                     const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                     fmi2Boolean logging)
{
    pthread_once(&load_once, load);
    if (runtime == NULL) {
        fprintf(stderr, "%s\n", load_error);
        if (functions != NULL && functions->logger != NULL) {
            functions->logger(functions->componentEnvironment, name, fmi2Error, "Error", load_error);
        }
        return NULL;
    }
    instance *in = calloc(1, sizeof *in);
    if (in == NULL) return NULL;
    if (functions != NULL) in->host = *functions;
    in->ours = in->host;
    in->ours.logger = filtered_logger;
    in->ours.componentEnvironment = in;
    snprintf(in->name, sizeof in->name, "%s", name ? name : "");
    in->step = internal_step(resources);
    in->component = real_fmi2Instantiate(name, type, guid, resources, &in->ours, visible, logging);
    if (in->component == NULL) {
        free(in);
        return NULL;
    }
    pthread_mutex_lock(&instances_lock);
    in->next = instances;
    instances = in;
    pthread_mutex_unlock(&instances_lock);
    return in->component;
}

EXPORT void fmi2FreeInstance(fmi2Component c)
{
    if (runtime == NULL || c == NULL) return;
    real_fmi2FreeInstance(c);
    pthread_mutex_lock(&instances_lock);
    for (instance **p = &instances; *p != NULL; p = &(*p)->next) {
        if ((*p)->component == c) {
            instance *gone = *p;
            *p = gone->next;
            free(gone);
            break;
        }
    }
    pthread_mutex_unlock(&instances_lock);
}

EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noset)
{
    if (runtime == NULL || c == NULL) return fmi2Error;
    instance *in = find(c);
    if (in != NULL && in->step > 0.0) {
        double n = h / in->step;
        if (!(n >= 1.0 - 1e-9) || fabs(n - floor(n + 0.5)) > 1e-9 * n) {
            if (in->host.logger != NULL) {
                char text[512];
                snprintf(text, sizeof text,
                         "fmi2DoStep: refused: communicationStepSize = %.17g is not a whole number of this FMU's "
                         "internal steps of %.17g s (its DefaultExperiment stepSize): the container would return "
                         "the outputs of its last internal point before t + h",
                         h, in->step);
                in->host.logger(in->host.componentEnvironment, in->name, fmi2Error, "Error", text);
            }
            return fmi2Error;
        }
    }
    return real_fmi2DoStep(c, t, h, noset);
}

#define FORWARD(name, params, args)                                                                            \
    EXPORT fmi2Status name params                                                                              \
    {                                                                                                          \
        if (runtime == NULL || real_##name == NULL) return fmi2Error;                                          \
        return real_##name args;                                                                               \
    }
TOWFMU_FUNCTIONS(FORWARD)
