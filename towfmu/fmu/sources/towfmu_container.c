/* towfmu's container runtime: one FMI 2.0 co-simulation FMU that runs several FMUs inside it.
 *
 * Written for towfmu (MIT licence) from the FMI 2.0 standard headers (towfmu/fmu/native/fmi). The
 * whole-tow FMU (towfmu export-pair, towfmu/ssp/pair_fmu.py) holds the component FMUs unzipped under
 * resources/, and resources/towfmu_container.txt, written by the Python side from the system
 * description, says what to do with them:
 *
 *   towfmu-container 1                      the format
 *   guid <GUID>                             the container FMU's GUID (checked at fmi2Instantiate)
 *   step <dt>                               the internal step [s]
 *   fmu <k> <modelIdentifier> <folder>      a component FMU, unzipped in resources/<folder>
 *   instance <i> <name> <k> <guid>          an instance of FMU k
 *   start <i> <vr> <value>                  a Real the instance is given before initialisation
 *   read <i> <vr>                           an output read after every step (slot: its rank for i)
 *   link <i> <vr> <j> <slot>                input vr of i <- slot of j
 *   dynamic <i>                             an instance whose read outputs do not feed through
 *   feedthrough <i>                         one whose do (in this, topological, order)
 *   parameter <cvr> <value> <n> (<i> <vr>)*n  container parameter cvr (0, 1, ...) fanned out to n
 *   output <cvr> <i> <slot>                 container output cvr (after the parameters)
 *   end
 *
 * Stepping: towfmu's master Jacobi(initial_propagation=True). At fmi2ExitInitializationMode, the
 * initial exchange (the dynamic instances' outputs, then the feedthrough ones evaluated in order,
 * then the dynamic ones' inputs); each internal step: every instance steps on its inputs, then
 * every output is read, then every input set from them. A communication step of h is n whole
 * internal steps of dt and, if h is not a whole number of them, a last one of the remainder:
 * the outputs are right at every communication point (those of Jacobi on that grid).
 *
 * Failures: fmi2Instantiate returns NULL with one logged line (and nothing left allocated) when
 * the data file, a component binary or a component instance fails; a component's fmi2Discard or
 * fmi2Error in a step is the container's, with the instance named. Messages of the components go
 * to the host's logger as "<instance>: <message>".
 *
 * FMU state: every instance's own state (their fmi2GetFMUstate) and the container's time, mode,
 * last exchange and parameter values; serialized as a magic line, the container's GUID, those
 * values, then each instance's serialized state with its length (a state of another FMU: refused).
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#ifdef TOWFMU_PIN_GLIBC /* this machine's cc: the few libc symbols at their x86-64 base versions */
__asm__(".symver dlopen,dlopen@GLIBC_2.2.5");
__asm__(".symver dlsym,dlsym@GLIBC_2.2.5");
__asm__(".symver dlclose,dlclose@GLIBC_2.2.5");
__asm__(".symver dlerror,dlerror@GLIBC_2.2.5");
#endif

#define DATA_FILE "towfmu_container.txt"
#define TIME_TOLERANCE 1e-9 /* as the FMUs' own (towfmu.physics.fmi_variables) */
#define MAX_TOKENS 256

enum mode { INSTANTIATED, INITIALIZING, STEPPING, STEP_FAILED, TERMINATED };

typedef struct {
    char *id;
    void *handle;
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2TerminateTYPE *terminate;
    fmi2ResetTYPE *reset;
    fmi2GetRealTYPE *get_real;
    fmi2SetRealTYPE *set_real;
    fmi2DoStepTYPE *do_step;
    fmi2SetDebugLoggingTYPE *debug;
    /* the FMU state functions: NULL if the FMU has none (the container's then refuse) */
    fmi2GetFMUstateTYPE *get_state;
    fmi2SetFMUstateTYPE *set_state;
    fmi2FreeFMUstateTYPE *free_state;
    fmi2SerializedFMUstateSizeTYPE *state_size;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
    char *folder;
} library;

struct container;

typedef struct {
    struct container *owner;
    char *name;
    char *guid;
    int lib;
    fmi2Component c;
    fmi2CallbackFunctions callbacks;
    size_t nread, nin, nstart;
    fmi2ValueReference *read_vr, *in_vr, *start_vr;
    double *cache, *in_val, *start_val;
    int *in_src, *in_slot;
} component;

typedef struct {
    double start, value;
    size_t n;
    int *inst;
    fmi2ValueReference *vr;
} parameter;

typedef struct {
    int inst, slot;
} output;

typedef struct container {
    char *name;
    fmi2CallbackFunctions host;
    int logging;
    char *guid;
    double step, time, start_time;
    enum mode mode;
    fmi2Status last_status;
    size_t nlib, ninst, nparam, noutput, ndynamic, nfeed;
    library *libs;
    component *inst;
    parameter *params;
    output *outputs;
    int *dynamic, *feed;
} container;

/* -------------------------------------------------------------------------------- logging */

static void send(container *ct, fmi2Status status, const char *category, const char *text)
{
    if (ct == NULL || ct->host.logger == NULL) return;
    char escaped[8192]; /* the host reads a format string: every % doubled */
    size_t j = 0;
    for (const char *p = text; *p && j + 2 < sizeof escaped; ++p) {
        escaped[j++] = *p;
        if (*p == '%') escaped[j++] = '%';
    }
    escaped[j] = '\0';
    ct->host.logger(ct->host.componentEnvironment, ct->name, status, category, escaped);
}

static void say(container *ct, fmi2Status status, const char *fmt, ...)
{
    if (status == fmi2OK && !ct->logging) return;
    char text[4096];
    va_list args;
    va_start(args, fmt);
    vsnprintf(text, sizeof text, fmt, args);
    va_end(args);
    static const char *const CATEGORIES[] = {"logStatusOK",      "logStatusWarning", "logStatusDiscard",
                                             "logStatusError",   "logStatusFatal",   "logStatusPending"};
    send(ct, status, CATEGORIES[status <= fmi2Pending ? status : fmi2Error], text);
}

/* The components' logger: "<instance>: <message>" to the host's. */
static void forward(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                    fmi2String message, ...)
{
    component *in = (component *)env;
    (void)name;
    if (in == NULL) return;
    char body[4096], text[4400];
    va_list args;
    va_start(args, message);
    vsnprintf(body, sizeof body, message ? message : "", args);
    va_end(args);
    snprintf(text, sizeof text, "%s: %s", in->name, body);
    send(in->owner, status, category ? category : "", text);
}

/* ------------------------------------------------------------------------------- memory */

static void *grow(void *array, size_t n, size_t size)
{ /* room for element n (0-based) of an array of n elements */
    void *p = realloc(array, (n + 1) * size);
    if (p == NULL) {
        free(array);
        return NULL;
    }
    memset((char *)p + n * size, 0, size);
    return p;
}

static char *copy(const char *s)
{
    size_t n = strlen(s) + 1;
    char *p = malloc(n);
    if (p) memcpy(p, s, n);
    return p;
}

static void release(container *ct)
{
    if (ct == NULL) return;
    for (size_t i = 0; i < ct->ninst; ++i) {
        component *in = &ct->inst[i];
        if (in->c != NULL && in->lib >= 0 && (size_t)in->lib < ct->nlib) ct->libs[in->lib].free_instance(in->c);
        free(in->name), free(in->guid), free(in->read_vr), free(in->in_vr), free(in->start_vr);
        free(in->cache), free(in->in_val), free(in->start_val), free(in->in_src), free(in->in_slot);
    }
    for (size_t k = 0; k < ct->nlib; ++k) {
        if (ct->libs[k].handle != NULL) dlclose(ct->libs[k].handle);
        free(ct->libs[k].id), free(ct->libs[k].folder);
    }
    for (size_t p = 0; p < ct->nparam; ++p) free(ct->params[p].inst), free(ct->params[p].vr);
    free(ct->libs), free(ct->inst), free(ct->params), free(ct->outputs), free(ct->dynamic), free(ct->feed);
    free(ct->name), free(ct->guid);
    free(ct);
}

/* ------------------------------------------------------------------------------- the data file */

/* The file path of a file URI (file:///a/b, file:/a/b, file://localhost/a/b), percent-decoded. */
static char *uri_path(const char *uri)
{
    if (uri == NULL) return NULL;
    const char *p = uri;
    if (strncmp(p, "file://localhost/", 17) == 0) p += 16;
    else if (strncmp(p, "file:///", 8) == 0) p += 7;
    else if (strncmp(p, "file://", 7) == 0) p += 7;
    else if (strncmp(p, "file:", 5) == 0) p += 5;
    char *out = malloc(strlen(p) + 1);
    if (out == NULL) return NULL;
    size_t j = 0;
    for (; *p; ++p) {
        if (p[0] == '%' && p[1] && p[2]) {
            char hex[3] = {p[1], p[2], 0};
            out[j++] = (char)strtol(hex, NULL, 16);
            p += 2;
        } else {
            out[j++] = *p;
        }
    }
    while (j > 1 && out[j - 1] == '/') --j;
    out[j] = '\0';
    return out;
}

/* file://<path>, percent-encoded but for unreserved characters and '/'. */
static char *path_uri(const char *path)
{
    char *out = malloc(8 + 3 * strlen(path) + 1);
    if (out == NULL) return NULL;
    strcpy(out, "file://");
    char *o = out + 7;
    for (const unsigned char *p = (const unsigned char *)path; *p; ++p) {
        if ((*p >= 'a' && *p <= 'z') || (*p >= 'A' && *p <= 'Z') || (*p >= '0' && *p <= '9') || strchr("-._~/", *p)) {
            *o++ = (char)*p;
        } else {
            o += sprintf(o, "%%%02X", *p);
        }
    }
    *o = '\0';
    return out;
}

static library *lib_of(container *ct, component *in) { return &ct->libs[in->lib]; }

static int index_ok(long i, size_t n) { return i >= 0 && (size_t)i < n; }

/* Read the data file into ct; 0, or -1 with why. */
static int parse(container *ct, const char *resources, char *why, size_t size)
{
    char file[4096];
    snprintf(file, sizeof file, "%s/%s", resources, DATA_FILE);
    FILE *f = fopen(file, "r");
    if (f == NULL) {
        snprintf(why, size, "cannot read %s", file);
        return -1;
    }
    char line[8192];
    int lineno = 0, ended = 0, bad = 0;
    while (!bad && !ended && fgets(line, sizeof line, f) != NULL) {
        ++lineno;
        char *tok[MAX_TOKENS];
        int n = 0;
        char *save = NULL;
        for (char *s = strtok_r(line, " \t\r\n", &save); s && n < MAX_TOKENS; s = strtok_r(NULL, " \t\r\n", &save))
            tok[n++] = s;
        if (n == 0) continue;
        const char *key = tok[0];
#define NEED(count)            \
    if (n != (count)) {        \
        bad = 1;               \
        break;                 \
    }
        do {
            if (lineno == 1) {
                bad = strcmp(key, "towfmu-container") != 0 || n != 2 || strcmp(tok[1], "1") != 0;
            } else if (!strcmp(key, "guid")) {
                NEED(2);
                ct->guid = copy(tok[1]);
            } else if (!strcmp(key, "step")) {
                NEED(2);
                ct->step = strtod(tok[1], NULL);
                bad = !(ct->step > 0.0 && isfinite(ct->step));
            } else if (!strcmp(key, "fmu")) {
                NEED(4);
                if (strtol(tok[1], NULL, 10) != (long)ct->nlib || !(ct->libs = grow(ct->libs, ct->nlib, sizeof *ct->libs))) {
                    bad = 1;
                    break;
                }
                library *lib = &ct->libs[ct->nlib++];
                lib->id = copy(tok[2]);
                lib->folder = copy(tok[3]);
            } else if (!strcmp(key, "instance")) {
                NEED(5);
                long k = strtol(tok[3], NULL, 10);
                if (strtol(tok[1], NULL, 10) != (long)ct->ninst || !index_ok(k, ct->nlib) ||
                    !(ct->inst = grow(ct->inst, ct->ninst, sizeof *ct->inst))) {
                    bad = 1;
                    break;
                }
                component *in = &ct->inst[ct->ninst++];
                in->name = copy(tok[2]);
                in->lib = (int)k;
                in->guid = copy(tok[4]);
            } else if (!strcmp(key, "start") || !strcmp(key, "read")) {
                long i = strtol(tok[1], NULL, 10);
                int start = key[0] == 's';
                if (n != (start ? 4 : 3) || !index_ok(i, ct->ninst)) {
                    bad = 1;
                    break;
                }
                component *in = &ct->inst[i];
                fmi2ValueReference vr = (fmi2ValueReference)strtoul(tok[2], NULL, 10);
                if (start) {
                    if (!(in->start_vr = grow(in->start_vr, in->nstart, sizeof *in->start_vr)) ||
                        !(in->start_val = grow(in->start_val, in->nstart, sizeof *in->start_val))) {
                        bad = 1;
                        break;
                    }
                    in->start_vr[in->nstart] = vr;
                    in->start_val[in->nstart++] = strtod(tok[3], NULL);
                } else {
                    if (!(in->read_vr = grow(in->read_vr, in->nread, sizeof *in->read_vr)) ||
                        !(in->cache = grow(in->cache, in->nread, sizeof *in->cache))) {
                        bad = 1;
                        break;
                    }
                    in->read_vr[in->nread++] = vr;
                }
            } else if (!strcmp(key, "link")) {
                NEED(5);
                long i = strtol(tok[1], NULL, 10), j = strtol(tok[3], NULL, 10), s = strtol(tok[4], NULL, 10);
                if (!index_ok(i, ct->ninst) || !index_ok(j, ct->ninst) || !index_ok(s, ct->inst[j].nread)) {
                    bad = 1;
                    break;
                }
                component *in = &ct->inst[i];
                if (!(in->in_vr = grow(in->in_vr, in->nin, sizeof *in->in_vr)) ||
                    !(in->in_val = grow(in->in_val, in->nin, sizeof *in->in_val)) ||
                    !(in->in_src = grow(in->in_src, in->nin, sizeof *in->in_src)) ||
                    !(in->in_slot = grow(in->in_slot, in->nin, sizeof *in->in_slot))) {
                    bad = 1;
                    break;
                }
                in->in_vr[in->nin] = (fmi2ValueReference)strtoul(tok[2], NULL, 10);
                in->in_src[in->nin] = (int)j;
                in->in_slot[in->nin++] = (int)s;
            } else if (!strcmp(key, "dynamic") || !strcmp(key, "feedthrough")) {
                NEED(2);
                long i = strtol(tok[1], NULL, 10);
                int dyn = key[0] == 'd';
                size_t *count = dyn ? &ct->ndynamic : &ct->nfeed;
                int **list = dyn ? &ct->dynamic : &ct->feed;
                if (!index_ok(i, ct->ninst) || !(*list = grow(*list, *count, sizeof **list))) {
                    bad = 1;
                    break;
                }
                (*list)[(*count)++] = (int)i;
            } else if (!strcmp(key, "parameter")) {
                if (n < 4) {
                    bad = 1;
                    break;
                }
                long cvr = strtol(tok[1], NULL, 10), count = strtol(tok[3], NULL, 10);
                if (cvr != (long)ct->nparam || count < 1 || n != 4 + 2 * count ||
                    !(ct->params = grow(ct->params, ct->nparam, sizeof *ct->params))) {
                    bad = 1;
                    break;
                }
                parameter *p = &ct->params[ct->nparam++];
                p->start = p->value = strtod(tok[2], NULL);
                p->n = (size_t)count;
                p->inst = calloc((size_t)count, sizeof *p->inst);
                p->vr = calloc((size_t)count, sizeof *p->vr);
                if (p->inst == NULL || p->vr == NULL) {
                    bad = 1;
                    break;
                }
                for (long m = 0; m < count; ++m) {
                    long i = strtol(tok[4 + 2 * m], NULL, 10);
                    if (!index_ok(i, ct->ninst)) bad = 1;
                    p->inst[m] = (int)i;
                    p->vr[m] = (fmi2ValueReference)strtoul(tok[5 + 2 * m], NULL, 10);
                }
            } else if (!strcmp(key, "output")) {
                NEED(4);
                long cvr = strtol(tok[1], NULL, 10), i = strtol(tok[2], NULL, 10), s = strtol(tok[3], NULL, 10);
                if (cvr != (long)(ct->nparam + ct->noutput) || !index_ok(i, ct->ninst) ||
                    !index_ok(s, ct->inst[i].nread) || !(ct->outputs = grow(ct->outputs, ct->noutput, sizeof *ct->outputs))) {
                    bad = 1;
                    break;
                }
                ct->outputs[ct->noutput].inst = (int)i;
                ct->outputs[ct->noutput++].slot = (int)s;
            } else if (!strcmp(key, "end")) {
                ended = 1;
            } else {
                bad = 1;
            }
        } while (0);
#undef NEED
    }
    fclose(f);
    if (bad || !ended || ct->guid == NULL || ct->step <= 0.0 || ct->ninst == 0) {
        snprintf(why, size, "%s: %s at line %d", file, bad ? "not understood" : "incomplete", lineno);
        return -1;
    }
    return 0;
}

/* The guid attribute of <folder>/modelDescription.xml (its first: the root element's) into out. */
static int model_guid(const char *resources, const char *folder, char *out, size_t size)
{
    char path[4096], text[16384];
    snprintf(path, sizeof path, "%s/%s/modelDescription.xml", resources, folder);
    FILE *f = fopen(path, "r");
    if (f == NULL) return -1;
    size_t n = fread(text, 1, sizeof text - 1, f);
    fclose(f);
    text[n] = '\0';
    const char *p = strstr(text, " guid=\"");
    const char *q = p ? strchr(p + 7, '"') : NULL;
    if (q == NULL || (size_t)(q - p - 7) >= size) return -1;
    memcpy(out, p + 7, (size_t)(q - p - 7));
    out[q - p - 7] = '\0';
    return 0;
}

/* Every instance's FMU is the one the plan was made for (its model description's GUID); 0, or -1 with why. */
static int check_guids(container *ct, const char *resources, char *why, size_t size)
{
    for (size_t i = 0; i < ct->ninst; ++i) {
        component *in = &ct->inst[i];
        library *lib = lib_of(ct, in);
        char guid[256];
        if (model_guid(resources, lib->folder, guid, sizeof guid) != 0) {
            snprintf(why, size, "no GUID in %s/%s/modelDescription.xml", resources, lib->folder);
            return -1;
        }
        if (strcmp(guid, in->guid) != 0) {
            snprintf(why, size, "the component FMU %s inside is not the one this FMU was made with (GUID %s, not %s)",
                     lib->id, guid, in->guid);
            return -1;
        }
    }
    return 0;
}

/* dlopen every component FMU's linux64 binary; 0, or -1 with why. */
static int load(container *ct, const char *resources, char *why, size_t size)
{
    for (size_t k = 0; k < ct->nlib; ++k) {
        library *lib = &ct->libs[k];
        char path[4096];
        snprintf(path, sizeof path, "%s/%s/binaries/linux64/%s.so", resources, lib->folder, lib->id);
        /* RTLD_NODELETE: a component's code stays mapped after dlclose (as Python's extension modules: the
         * FMUs inside run Python, whose exit handlers may still call into them) */
        lib->handle = dlopen(path, RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
        if (lib->handle == NULL) {
            const char *e = dlerror();
            snprintf(why, size, "cannot load the component FMU %s: %s", lib->id, e ? e : path);
            return -1;
        }
#define SYMBOL(field, name)                                                                       \
    if ((*(void **)&lib->field = dlsym(lib->handle, #name)) == NULL) {                            \
        snprintf(why, size, "the component FMU %s's binary has no %s", lib->id, #name);             \
        return -1;                                                                                \
    }
        SYMBOL(instantiate, fmi2Instantiate)
        SYMBOL(free_instance, fmi2FreeInstance)
        SYMBOL(setup, fmi2SetupExperiment)
        SYMBOL(enter, fmi2EnterInitializationMode)
        SYMBOL(exit_init, fmi2ExitInitializationMode)
        SYMBOL(terminate, fmi2Terminate)
        SYMBOL(reset, fmi2Reset)
        SYMBOL(get_real, fmi2GetReal)
        SYMBOL(set_real, fmi2SetReal)
        SYMBOL(do_step, fmi2DoStep)
        SYMBOL(debug, fmi2SetDebugLogging)
#undef SYMBOL
        *(void **)&lib->get_state = dlsym(lib->handle, "fmi2GetFMUstate");
        *(void **)&lib->set_state = dlsym(lib->handle, "fmi2SetFMUstate");
        *(void **)&lib->free_state = dlsym(lib->handle, "fmi2FreeFMUstate");
        *(void **)&lib->state_size = dlsym(lib->handle, "fmi2SerializedFMUstateSize");
        *(void **)&lib->serialize = dlsym(lib->handle, "fmi2SerializeFMUstate");
        *(void **)&lib->deserialize = dlsym(lib->handle, "fmi2DeSerializeFMUstate");
    }
    return 0;
}

/* --------------------------------------------------------------------------- the exchange */

/* The worst of two statuses. */
static fmi2Status worst(fmi2Status a, fmi2Status b) { return a > b ? a : b; }

static fmi2Status checked(container *ct, component *in, const char *call, fmi2Status status)
{
    if (status > fmi2Warning) say(ct, status, "%s: %s returned %s", in->name, call,
                                  status == fmi2Discard ? "fmi2Discard" : status == fmi2Error ? "fmi2Error" : "fmi2Fatal");
    return status;
}

static fmi2Status read_outputs(container *ct, component *in)
{
    if (in->nread == 0) return fmi2OK;
    return checked(ct, in, "fmi2GetReal", lib_of(ct, in)->get_real(in->c, in->read_vr, in->nread, in->cache));
}

static fmi2Status write_inputs(container *ct, component *in)
{
    if (in->nin == 0) return fmi2OK;
    for (size_t m = 0; m < in->nin; ++m) in->in_val[m] = ct->inst[in->in_src[m]].cache[in->in_slot[m]];
    return checked(ct, in, "fmi2SetReal", lib_of(ct, in)->set_real(in->c, in->in_vr, in->nin, in->in_val));
}

/* Jacobi's initial exchange (towfmu.master.coupling.Coupling.exchange). */
static fmi2Status exchange(container *ct)
{
    fmi2Status s = fmi2OK;
    for (size_t d = 0; d < ct->ndynamic && s <= fmi2Warning; ++d) s = worst(s, read_outputs(ct, &ct->inst[ct->dynamic[d]]));
    for (size_t f = 0; f < ct->nfeed && s <= fmi2Warning; ++f) {
        component *in = &ct->inst[ct->feed[f]];
        s = worst(s, write_inputs(ct, in));
        if (s <= fmi2Warning) s = worst(s, read_outputs(ct, in));
    }
    for (size_t d = 0; d < ct->ndynamic && s <= fmi2Warning; ++d) s = worst(s, write_inputs(ct, &ct->inst[ct->dynamic[d]]));
    return s;
}

/* One internal step of Jacobi: all step, all outputs read, all inputs set. */
static fmi2Status internal_step(container *ct, double t, double h)
{
    fmi2Status s = fmi2OK;
    for (size_t i = 0; i < ct->ninst; ++i) {
        component *in = &ct->inst[i];
        fmi2Status r = lib_of(ct, in)->do_step(in->c, t, h, fmi2True);
        if (r > fmi2Warning) {
            say(ct, r, "%s: the step from t = %.17g by %.17g returned %s", in->name, t, h,
                r == fmi2Discard ? "fmi2Discard" : r == fmi2Error ? "fmi2Error" : "fmi2Fatal");
            for (size_t j = 0; j < ct->ninst; ++j) read_outputs(ct, &ct->inst[j]); /* what it came to */
            return r;
        }
        s = worst(s, r);
    }
    for (size_t i = 0; i < ct->ninst && s <= fmi2Warning; ++i) s = worst(s, read_outputs(ct, &ct->inst[i]));
    for (size_t i = 0; i < ct->ninst && s <= fmi2Warning; ++i) s = worst(s, write_inputs(ct, &ct->inst[i]));
    return s;
}

static fmi2Status apply_starts(container *ct)
{
    fmi2Status s = fmi2OK;
    for (size_t i = 0; i < ct->ninst && s <= fmi2Warning; ++i) {
        component *in = &ct->inst[i];
        if (in->nstart) s = worst(s, checked(ct, in, "fmi2SetReal", lib_of(ct, in)->set_real(in->c, in->start_vr, in->nstart, in->start_val)));
    }
    return s;
}

static fmi2Status apply_parameter(container *ct, parameter *p)
{
    fmi2Status s = fmi2OK;
    for (size_t m = 0; m < p->n && s <= fmi2Warning; ++m) {
        component *in = &ct->inst[p->inst[m]];
        s = worst(s, checked(ct, in, "fmi2SetReal", lib_of(ct, in)->set_real(in->c, &p->vr[m], 1, &p->value)));
    }
    return s;
}

/* ----------------------------------------------------------------------------- FMI 2.0 */

FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }

FMI2_Export fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                                          const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                          fmi2Boolean logging)
{
    (void)visible;
    container *ct = calloc(1, sizeof *ct);
    if (ct == NULL) return NULL;
    if (functions != NULL) memcpy(&ct->host, functions, sizeof ct->host); /* its members are const */
    ct->name = copy(name ? name : "");
    ct->logging = logging == fmi2True;
    char why[4600] = "";
    char *resources = uri_path(location);
    if (ct->name == NULL || resources == NULL) {
        snprintf(why, sizeof why, "%s", ct->name ? "no fmuResourceLocation" : "out of memory");
    } else if (type != fmi2CoSimulation) {
        snprintf(why, sizeof why, "this FMU is for co-simulation only (fmuType = fmi2CoSimulation)");
    } else if (parse(ct, resources, why, sizeof why) == 0 && guid != NULL && strcmp(guid, ct->guid) != 0) {
        snprintf(why, sizeof why, "fmuGUID %s is not this FMU's (%s)", guid, ct->guid);
    } else if (why[0] == '\0' && check_guids(ct, resources, why, sizeof why) == 0) {
        load(ct, resources, why, sizeof why);
    }
    for (size_t i = 0; i < ct->ninst && why[0] == '\0'; ++i) {
        component *in = &ct->inst[i];
        library *lib = lib_of(ct, in);
        char folder[4200];
        snprintf(folder, sizeof folder, "%s/%s/resources", resources, lib->folder);
        char *uri = path_uri(folder);
        in->owner = ct;
        int own = ct->host.allocateMemory == NULL || ct->host.freeMemory == NULL;
        fmi2CallbackFunctions callbacks = {forward, own ? calloc : ct->host.allocateMemory,
                                           own ? free : ct->host.freeMemory, NULL, in};
        memcpy(&in->callbacks, &callbacks, sizeof callbacks);
        in->c = uri ? lib->instantiate(in->name, fmi2CoSimulation, in->guid, uri, &in->callbacks, fmi2False,
                                       logging)
                    : NULL;
        free(uri);
        if (in->c == NULL) {
            snprintf(why, sizeof why, "the component %s (%s) failed to instantiate%s", in->name, lib->id,
                     ct->host.logger ? " (its own messages above)" : "");
        }
    }
    free(resources);
    if (why[0] != '\0') {
        say(ct, fmi2Error, "fmi2Instantiate: towfmu container %s: %s; no instance", ct->name ? ct->name : "", why);
        release(ct);
        return NULL;
    }
    ct->mode = INSTANTIATED;
    say(ct, fmi2OK, "towfmu container: %zu instances of %zu FMUs, internal step %.17g s", ct->ninst, ct->nlib,
        ct->step);
    return ct;
}

FMI2_Export void fmi2FreeInstance(fmi2Component c) { release((container *)c); }

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[])
{
    container *ct = (container *)c;
    if (ct == NULL) return fmi2Error;
    ct->logging = on == fmi2True;
    fmi2Status s = fmi2OK;
    for (size_t i = 0; i < ct->ninst; ++i) {
        component *in = &ct->inst[i];
        s = worst(s, lib_of(ct, in)->debug(in->c, on, n, categories));
    }
    return s;
}

static fmi2Status refused(container *ct, const char *call, const char *why)
{
    say(ct, fmi2Error, "%s: refused: %s", call, why);
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                           fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    container *ct = (container *)c;
    if (ct == NULL) return fmi2Error;
    if (ct->mode != INSTANTIATED) return refused(ct, "fmi2SetupExperiment", "allowed only after fmi2Instantiate");
    fmi2Status s = fmi2OK;
    for (size_t i = 0; i < ct->ninst && s <= fmi2Warning; ++i) {
        component *in = &ct->inst[i];
        s = worst(s, checked(ct, in, "fmi2SetupExperiment",
                             lib_of(ct, in)->setup(in->c, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime)));
    }
    ct->start_time = ct->time = startTime;
    return s;
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    container *ct = (container *)c;
    if (ct == NULL) return fmi2Error;
    if (ct->mode != INSTANTIATED) return refused(ct, "fmi2EnterInitializationMode", "allowed only after fmi2Instantiate");
    /* as towfmu's master: the parameters after fmi2SetupExperiment, before fmi2EnterInitializationMode */
    fmi2Status s = apply_starts(ct);
    for (size_t p = 0; p < ct->nparam && s <= fmi2Warning; ++p) s = worst(s, apply_parameter(ct, &ct->params[p]));
    for (size_t i = 0; i < ct->ninst && s <= fmi2Warning; ++i) {
        component *in = &ct->inst[i];
        s = worst(s, checked(ct, in, "fmi2EnterInitializationMode", lib_of(ct, in)->enter(in->c)));
    }
    if (s <= fmi2Warning) ct->mode = INITIALIZING;
    return s;
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    container *ct = (container *)c;
    if (ct == NULL) return fmi2Error;
    if (ct->mode != INITIALIZING)
        return refused(ct, "fmi2ExitInitializationMode", "allowed only after fmi2EnterInitializationMode");
    fmi2Status s = fmi2OK;
    for (size_t i = 0; i < ct->ninst && s <= fmi2Warning; ++i) {
        component *in = &ct->inst[i];
        s = worst(s, checked(ct, in, "fmi2ExitInitializationMode", lib_of(ct, in)->exit_init(in->c)));
    }
    if (s <= fmi2Warning) s = worst(s, exchange(ct));
    if (s <= fmi2Warning) ct->mode = STEPPING;
    ct->last_status = s;
    return s;
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component c)
{
    container *ct = (container *)c;
    if (ct == NULL) return fmi2Error;
    fmi2Status s = fmi2OK;
    for (size_t i = 0; i < ct->ninst; ++i) {
        component *in = &ct->inst[i];
        s = worst(s, checked(ct, in, "fmi2Terminate", lib_of(ct, in)->terminate(in->c)));
    }
    ct->mode = TERMINATED;
    return s;
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component c)
{
    container *ct = (container *)c;
    if (ct == NULL) return fmi2Error;
    fmi2Status s = fmi2OK;
    for (size_t i = 0; i < ct->ninst; ++i) {
        component *in = &ct->inst[i];
        s = worst(s, checked(ct, in, "fmi2Reset", lib_of(ct, in)->reset(in->c)));
    }
    for (size_t p = 0; p < ct->nparam; ++p) ct->params[p].value = ct->params[p].start;
    ct->time = ct->start_time = 0.0;
    ct->last_status = fmi2OK;
    ct->mode = INSTANTIATED;
    return s;
}

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    container *ct = (container *)c;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (ct == NULL) return fmi2Error;
    char why[512];
    if (ct->mode != STEPPING) {
        return refused(ct, "fmi2DoStep", ct->mode == STEP_FAILED ? "an earlier step of an instance inside did not complete"
                                                                 : "allowed only after fmi2ExitInitializationMode");
    }
    if (!(h > 0.0 && isfinite(h))) {
        snprintf(why, sizeof why, "communicationStepSize = %.17g must be positive and finite", h);
        return refused(ct, "fmi2DoStep", why);
    }
    if (!(isfinite(t) && fabs(t - ct->time) <= TIME_TOLERANCE * fmax(1.0, fabs(ct->time)))) {
        snprintf(why, sizeof why, "currentCommunicationPoint = %.17g is not the FMU's time %.17g (where its last step ended)",
                 t, ct->time);
        return refused(ct, "fmi2DoStep", why);
    }
    /* n whole internal steps of dt exactly, then the remainder (none when h is a whole number of them
     * but for rounding: hosts pass h = t_k+1 - t_k, and towfmu's master steps by dt itself, bit for bit;
     * the FMUs inside then lag the host's time by less than 1e-9 dt a step, within their tolerance) */
    double dt = ct->step;
    double n = floor(h / dt + 1e-9);
    double rest = h - n * dt;
    if (rest <= 1e-9 * dt) rest = 0.0;
    fmi2Status s = fmi2OK;
    double at = ct->time;
    for (double k = 0; k < n && s <= fmi2Warning; ++k) {
        s = worst(s, internal_step(ct, at, dt));
        if (s <= fmi2Warning) at = ct->time + (k + 1) * dt;
    }
    if (rest > 0.0 && s <= fmi2Warning) {
        s = worst(s, internal_step(ct, at, rest));
        if (s <= fmi2Warning) at += rest;
    }
    ct->last_status = s;
    if (s > fmi2Warning) {
        ct->time = at; /* the last internal point reached */
        ct->mode = STEP_FAILED;
        return s;
    }
    ct->time = t + h;
    return s;
}

FMI2_Export fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[])
{
    container *ct = (container *)c;
    if (ct == NULL) return fmi2Error;
    for (size_t m = 0; m < n; ++m) {
        if (vr[m] < ct->nparam) {
            value[m] = ct->params[vr[m]].value;
        } else if (vr[m] < ct->nparam + ct->noutput) {
            output *o = &ct->outputs[vr[m] - ct->nparam];
            component *in = &ct->inst[o->inst];
            if (ct->mode == INSTANTIATED || ct->mode == INITIALIZING) { /* not exchanged yet: the instance's own */
                fmi2Status s = lib_of(ct, in)->get_real(in->c, &in->read_vr[o->slot], 1, &value[m]);
                if (s > fmi2Warning) return checked(ct, in, "fmi2GetReal", s);
            } else {
                value[m] = in->cache[o->slot];
            }
        } else {
            char why[128];
            snprintf(why, sizeof why, "no Real variable has value reference %u", vr[m]);
            return refused(ct, "fmi2GetReal", why);
        }
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[])
{
    container *ct = (container *)c;
    if (ct == NULL) return fmi2Error;
    for (size_t m = 0; m < n; ++m) {
        char why[160];
        if (vr[m] >= ct->nparam) {
            snprintf(why, sizeof why, "value reference %u is not a parameter (the FMU has no inputs)", vr[m]);
            return refused(ct, "fmi2SetReal", why);
        }
        if (ct->mode != INSTANTIATED && ct->mode != INITIALIZING) {
            snprintf(why, sizeof why, "parameter %u is fixed: set it before fmi2ExitInitializationMode", vr[m]);
            return refused(ct, "fmi2SetReal", why);
        }
        parameter *p = &ct->params[vr[m]];
        p->value = value[m];
        if (ct->mode == INITIALIZING) {
            fmi2Status s = apply_parameter(ct, p);
            if (s > fmi2Warning) return s;
        }
    }
    return fmi2OK;
}

static fmi2Status no_variables(container *ct, const char *call, size_t n)
{
    if (ct == NULL) return fmi2Error;
    return n == 0 ? fmi2OK : refused(ct, call, "the FMU has Real variables only");
}

FMI2_Export fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[])
{
    (void)vr, (void)v;
    return no_variables((container *)c, "fmi2GetInteger", n);
}

FMI2_Export fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[])
{
    (void)vr, (void)v;
    return no_variables((container *)c, "fmi2GetBoolean", n);
}

FMI2_Export fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[])
{
    (void)vr, (void)v;
    return no_variables((container *)c, "fmi2GetString", n);
}

FMI2_Export fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[])
{
    (void)vr, (void)v;
    return no_variables((container *)c, "fmi2SetInteger", n);
}

FMI2_Export fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[])
{
    (void)vr, (void)v;
    return no_variables((container *)c, "fmi2SetBoolean", n);
}

FMI2_Export fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[])
{
    (void)vr, (void)v;
    return no_variables((container *)c, "fmi2SetString", n);
}

static fmi2Status unsupported(fmi2Component c, const char *call, const char *why)
{
    return c == NULL ? fmi2Error : refused((container *)c, call, why);
}

/* ------------------------------------------------------------------------------ FMU state */

/* A state of the container: each instance's own, and what the container holds (its time, mode,
 * the outputs read and inputs set at the last exchange, the parameters' values). */
typedef struct {
    double time;
    int mode;
    int last_status;
    size_t nvalues, ninst;
    double *values;
    fmi2FMUstate *states;
} saved;

#define STATE_MAGIC "towfmu-container-state 1"

static size_t value_count(container *ct)
{
    size_t n = ct->nparam;
    for (size_t i = 0; i < ct->ninst; ++i) n += ct->inst[i].nread + ct->inst[i].nin;
    return n;
}

/* Copy the container's values into (to_saved) or out of s->values. */
static void copy_values(container *ct, saved *s, int to_saved)
{
    size_t k = 0;
    for (size_t i = 0; i < ct->ninst; ++i) {
        component *in = &ct->inst[i];
        double *parts[2] = {in->cache, in->in_val};
        size_t counts[2] = {in->nread, in->nin};
        for (int p = 0; p < 2; ++p) {
            for (size_t m = 0; m < counts[p]; ++m, ++k) {
                if (to_saved) s->values[k] = parts[p][m];
                else parts[p][m] = s->values[k];
            }
        }
    }
    for (size_t p = 0; p < ct->nparam; ++p, ++k) {
        if (to_saved) s->values[k] = ct->params[p].value;
        else ct->params[p].value = s->values[k];
    }
}

static int has_states(container *ct, int serialize)
{
    for (size_t k = 0; k < ct->nlib; ++k) {
        library *lib = &ct->libs[k];
        if (!lib->get_state || !lib->set_state || !lib->free_state) return 0;
        if (serialize && (!lib->state_size || !lib->serialize || !lib->deserialize)) return 0;
    }
    return 1;
}

static saved *new_saved(container *ct)
{
    saved *s = calloc(1, sizeof *s);
    if (s == NULL) return NULL;
    s->nvalues = value_count(ct);
    s->ninst = ct->ninst;
    s->values = calloc(s->nvalues + 1, sizeof *s->values);
    s->states = calloc(s->ninst, sizeof *s->states);
    if (s->values == NULL || s->states == NULL) {
        free(s->values), free(s->states), free(s);
        return NULL;
    }
    return s;
}

static void free_saved(container *ct, saved *s)
{
    if (s == NULL) return;
    for (size_t i = 0; i < s->ninst && i < ct->ninst; ++i) {
        component *in = &ct->inst[i];
        if (s->states[i] != NULL) lib_of(ct, in)->free_state(in->c, &s->states[i]);
    }
    free(s->values), free(s->states), free(s);
}

#define NO_STATE "an FMU inside cannot get and set its state"

FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    container *ct = (container *)c;
    if (ct == NULL || state == NULL) return fmi2Error;
    if (!has_states(ct, 0)) return refused(ct, "fmi2GetFMUstate", NO_STATE);
    saved *s = (saved *)*state;
    int fresh = s == NULL;
    if (fresh && (s = new_saved(ct)) == NULL) return refused(ct, "fmi2GetFMUstate", "out of memory");
    fmi2Status status = fmi2OK;
    for (size_t i = 0; i < ct->ninst && status <= fmi2Warning; ++i) {
        component *in = &ct->inst[i]; /* a state given back is overwritten in place (FMI 2.0) */
        status = worst(status, checked(ct, in, "fmi2GetFMUstate", lib_of(ct, in)->get_state(in->c, &s->states[i])));
    }
    if (status > fmi2Warning) {
        if (fresh) free_saved(ct, s);
        return status;
    }
    s->time = ct->time;
    s->mode = (int)ct->mode;
    s->last_status = (int)ct->last_status;
    copy_values(ct, s, 1);
    *state = s;
    return status;
}

FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    container *ct = (container *)c;
    if (ct == NULL) return fmi2Error;
    saved *s = (saved *)state;
    if (s == NULL || s->ninst != ct->ninst || s->nvalues != value_count(ct))
        return refused(ct, "fmi2SetFMUstate", "not a state of this FMU");
    if (!has_states(ct, 0)) return refused(ct, "fmi2SetFMUstate", NO_STATE);
    fmi2Status status = fmi2OK;
    for (size_t i = 0; i < ct->ninst && status <= fmi2Warning; ++i) {
        component *in = &ct->inst[i];
        status = worst(status, checked(ct, in, "fmi2SetFMUstate", lib_of(ct, in)->set_state(in->c, s->states[i])));
    }
    if (status > fmi2Warning) return status;
    ct->time = s->time;
    ct->mode = (enum mode)s->mode;
    ct->last_status = (fmi2Status)s->last_status;
    copy_values(ct, s, 0);
    return status;
}

FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    container *ct = (container *)c;
    if (ct == NULL || state == NULL) return fmi2Error;
    free_saved(ct, (saved *)*state);
    *state = NULL;
    return fmi2OK;
}

/* The serialized state: the magic, the GUID, time, mode, status, the values, then each instance's
 * serialized state with its length. */
static size_t header_size(container *ct, size_t nvalues)
{
    return sizeof STATE_MAGIC + strlen(ct->guid) + 1 + sizeof(double) + 2 * sizeof(int) + 2 * sizeof(size_t) +
           nvalues * sizeof(double);
}

FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *n)
{
    container *ct = (container *)c;
    saved *s = (saved *)state;
    if (ct == NULL || n == NULL) return fmi2Error;
    if (s == NULL || s->ninst != ct->ninst) return refused(ct, "fmi2SerializedFMUstateSize", "not a state of this FMU");
    if (!has_states(ct, 1)) return refused(ct, "fmi2SerializedFMUstateSize", NO_STATE);
    size_t total = header_size(ct, s->nvalues);
    for (size_t i = 0; i < ct->ninst; ++i) {
        component *in = &ct->inst[i];
        size_t size = 0;
        fmi2Status r = lib_of(ct, in)->state_size(in->c, s->states[i], &size);
        if (r > fmi2Warning) return checked(ct, in, "fmi2SerializedFMUstateSize", r);
        total += sizeof(size_t) + size;
    }
    *n = total;
    return fmi2OK;
}

#define PUT(ptr, size)                       \
    do {                                     \
        if (at + (size) > n) goto too_small; \
        memcpy(b + at, (ptr), (size));       \
        at += (size);                        \
    } while (0)

FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte b[], size_t n)
{
    container *ct = (container *)c;
    saved *s = (saved *)state;
    if (ct == NULL || b == NULL) return fmi2Error;
    if (s == NULL || s->ninst != ct->ninst) return refused(ct, "fmi2SerializeFMUstate", "not a state of this FMU");
    if (!has_states(ct, 1)) return refused(ct, "fmi2SerializeFMUstate", NO_STATE);
    size_t at = 0;
    PUT(STATE_MAGIC, sizeof STATE_MAGIC);
    PUT(ct->guid, strlen(ct->guid) + 1);
    PUT(&s->time, sizeof s->time);
    PUT(&s->mode, sizeof s->mode);
    PUT(&s->last_status, sizeof s->last_status);
    PUT(&s->nvalues, sizeof s->nvalues);
    PUT(&s->ninst, sizeof s->ninst);
    PUT(s->values, s->nvalues * sizeof(double));
    for (size_t i = 0; i < ct->ninst; ++i) {
        component *in = &ct->inst[i];
        library *lib = lib_of(ct, in);
        size_t size = 0;
        fmi2Status r = lib->state_size(in->c, s->states[i], &size);
        if (r > fmi2Warning) return checked(ct, in, "fmi2SerializedFMUstateSize", r);
        PUT(&size, sizeof size);
        if (at + size > n) goto too_small;
        r = lib->serialize(in->c, s->states[i], b + at, size);
        if (r > fmi2Warning) return checked(ct, in, "fmi2SerializeFMUstate", r);
        at += size;
    }
    return fmi2OK;
too_small:
    return refused(ct, "fmi2SerializeFMUstate", "the buffer is smaller than fmi2SerializedFMUstateSize said");
}

#define GET(ptr, size)                           \
    do {                                         \
        if (at + (size) > n) goto not_ours;      \
        memcpy((ptr), b + at, (size));           \
        at += (size);                            \
    } while (0)

FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *state)
{
    container *ct = (container *)c;
    if (ct == NULL || b == NULL || state == NULL) return fmi2Error;
    if (!has_states(ct, 1)) return refused(ct, "fmi2DeSerializeFMUstate", NO_STATE);
    size_t at = 0, glen = strlen(ct->guid) + 1;
    if (n < sizeof STATE_MAGIC + glen || memcmp(b, STATE_MAGIC, sizeof STATE_MAGIC) != 0 ||
        memcmp(b + sizeof STATE_MAGIC, ct->guid, glen) != 0)
        return refused(ct, "fmi2DeSerializeFMUstate", "not a state of this FMU (another FMU, or not a state)");
    at = sizeof STATE_MAGIC + glen;
    saved *s = new_saved(ct);
    if (s == NULL) return refused(ct, "fmi2DeSerializeFMUstate", "out of memory");
    size_t nvalues = 0, ninst = 0;
    GET(&s->time, sizeof s->time);
    GET(&s->mode, sizeof s->mode);
    GET(&s->last_status, sizeof s->last_status);
    GET(&nvalues, sizeof nvalues);
    GET(&ninst, sizeof ninst);
    if (nvalues != s->nvalues || ninst != s->ninst || s->mode < INSTANTIATED || s->mode > TERMINATED) goto not_ours;
    GET(s->values, nvalues * sizeof(double));
    for (size_t i = 0; i < ct->ninst; ++i) {
        component *in = &ct->inst[i];
        size_t size = 0;
        GET(&size, sizeof size);
        if (at + size > n) goto not_ours;
        fmi2Status r = lib_of(ct, in)->deserialize(in->c, b + at, size, &s->states[i]);
        if (r > fmi2Warning) {
            free_saved(ct, s);
            return checked(ct, in, "fmi2DeSerializeFMUstate", r);
        }
        at += size;
    }
    *state = s;
    return fmi2OK;
not_ours:
    free_saved(ct, s);
    return refused(ct, "fmi2DeSerializeFMUstate", "not a state of this FMU (truncated or of another plan)");
}

FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                                    const fmi2ValueReference z[], size_t nz, const fmi2Real dv[],
                                                    fmi2Real dz[])
{
    (void)u, (void)nu, (void)z, (void)nz, (void)dv, (void)dz;
    return unsupported(c, "fmi2GetDirectionalDerivative", "no directional derivatives (providesDirectionalDerivative is false)");
}

FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                                   const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr, (void)n, (void)order, (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives", "the FMU has no inputs");
}

FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                                    const fmi2Integer order[], fmi2Real value[])
{
    (void)vr, (void)n, (void)order, (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives", "no output derivatives (maxOutputDerivativeOrder is 0)");
}

FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c)
{
    return unsupported(c, "fmi2CancelStep", "fmi2DoStep never returns fmi2Pending");
}

FMI2_Export fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    container *ct = (container *)c;
    if (ct == NULL) return fmi2Error;
    if (s != fmi2DoStepStatus) return fmi2Discard;
    *value = ct->last_status;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    container *ct = (container *)c;
    if (ct == NULL) return fmi2Error;
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = ct->time;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s, (void)value;
    return c == NULL ? fmi2Error : fmi2Discard;
}

FMI2_Export fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    container *ct = (container *)c;
    if (ct == NULL) return fmi2Error;
    if (s != fmi2Terminated) return fmi2Discard;
    *value = ct->mode == STEP_FAILED ? fmi2True : fmi2False;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s, (void)value;
    return c == NULL ? fmi2Error : fmi2Discard;
}
