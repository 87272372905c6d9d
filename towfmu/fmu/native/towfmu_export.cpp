// towfmu's FMI 2.0 co-simulation wrapper for pythonfmu slaves.
//
// Derived from pythonfmu 0.7.0's pythonfmu-export (src/pythonfmu/{fmi2.cpp, PySlaveInstance.cpp,
// PyState.hpp}; MIT licence, see LICENSE-pythonfmu), built by towfmu/fmu/build.py and put in each FMU
// in place of pythonfmu's binary. The Python side (pythonfmu's Fmi2Slave) is unchanged; what differs:
//
//  1. Statuses. The slave is constructed with fmi_status=True and each entry point returns the
//     fmi2Status of the call as an integer (getters return their values, or a status instead), so a
//     call can answer fmi2Error or fmi2Discard (pythonfmu: fmi2OK, Discard from doStep, or Fatal).
//  2. A Python exception that still escapes an entry point gives fmi2Fatal and marks the instance
//     broken: later calls return fmi2Error at once without touching Python, and fmi2FreeInstance
//     frees it (pythonfmu released the Python objects at once and crashed on the next call).
//     A KeyboardInterrupt raised on entry to the Python code is answered with fmi2Error and the
//     interrupt is handed back to the host's Python (PyErr_SetInterrupt).
//  3. No leak per instantiation: the slave's class is taken from its imported module (pythonfmu
//     re-ran the whole script at every fmi2Instantiate and kept a new class, and its MRO list and
//     strings, each time: about 8 kB), and the resources folder is put on sys.path once.
//  4. A Python thread state kept per host thread: the first call from a thread takes a PyGILState
//     reference that is never given back, so later calls from that thread only take and release
//     the GIL (a thread pool's few threads keep one thread state each). pythonfmu called PyGILState_Ensure/Release around each call,
//     which, from a thread Python does not know (a C++ host's worker threads), creates and destroys
//     a whole thread state every time.
//  5. Per-call overhead: the slave's bound methods are looked up once per instance, called with
//     vectorcall, and the log queue is read only when it holds messages.
//  6. The logger: messages of status fmi2Warning and above always reach the host's logger;
//     fmi2OK messages only with logging on (and in the categories set by fmi2SetDebugLogging).
//  7. An interpreter started by the wrapper (a host without Python) installs no signal handlers
//     (Py_InitializeEx(0)), so Ctrl-C stays the host's.
//  8. The stable ABI: compiled with Py_LIMITED_API = 3.10, so one binary runs in every CPython >= 3.10
//     (pythonfmu's used the full API of the building Python). Calls go through PyObject_Vectorcall
//     where the running Python exports it (3.11 and later), else through PyObject_Call.

#define PY_SSIZE_T_CLEAN
#define Py_LIMITED_API 0x030A0000
#include <Python.h>

#include <dlfcn.h>

#include "fmi/fmi2Functions.h"

#include <algorithm>
#include <cctype>
#include <condition_variable>
#include <cstring>
#include <fstream>
#include <memory>
#include <mutex>
#include <signal.h>
#include <string>
#include <thread>
#include <vector>

namespace
{

// ---- calls: vectorcall where the running Python exports it (it is in the stable ABI from 3.12) ----

using VectorcallFn = PyObject* (*)(PyObject*, PyObject* const*, size_t, PyObject*);

PyObject* callN(PyObject* f, PyObject* const* args, size_t n)
{
    static const VectorcallFn vectorcall = reinterpret_cast<VectorcallFn>(dlsym(RTLD_DEFAULT, "PyObject_Vectorcall"));
    if (vectorcall != nullptr) return vectorcall(f, args, n, nullptr);
    PyObject* tuple = PyTuple_New(static_cast<Py_ssize_t>(n));
    if (tuple == nullptr) return nullptr;
    for (size_t i = 0; i < n; ++i) {
        Py_INCREF(args[i]);
        PyTuple_SetItem(tuple, static_cast<Py_ssize_t>(i), args[i]);
    }
    PyObject* result = PyObject_Call(f, tuple, nullptr);
    Py_DECREF(tuple);
    return result;
}

PyObject* call1(PyObject* f, PyObject* arg) { return callN(f, &arg, 1); }

// UTF-8 of a str (borrowed from it), or nullptr.
const char* utf8(PyObject* o) { return PyUnicode_AsUTF8AndSize(o, nullptr); }

// ---- the interpreter: initialised (and finalised) on a thread of its own when the host has none ----

class PyState
{
public:
    PyState()
        : thread_{&PyState::worker, this}
    {
        auto lock = std::unique_lock{mutex_};
        cv_.wait(lock, [&] { return constructed_; });
    }

    ~PyState()
    {
        {
            auto const lock = std::lock_guard{mutex_};
            destroyRequested_ = true;
        }
        cv_.notify_one();
        if (thread_.joinable()) thread_.join();
    }

private:
    void worker()
    {
        PyThreadState* mainThread = nullptr;
        if (!Py_IsInitialized()) {
            Py_InitializeEx(0);
            mainThread = PyEval_SaveThread();
        }
        {
            auto const lock = std::lock_guard{mutex_};
            constructed_ = true;
        }
        cv_.notify_one();
        if (mainThread != nullptr) {
            // The interpreter is left running when the library is unloaded (at the host's exit, in
            // practice): Py_Finalize would wait in threading._shutdown for the thread states that host
            // threads took with PyGILState_Ensure and never gave back, and the host would hang at exit
            // (seen in the ecos command line whenever the embedded Python had imported threading from a
            // host thread). An unloaded-and-reloaded FMU finds it initialised and uses it.
            auto lock = std::unique_lock{mutex_};
            cv_.wait(lock, [&] { return destroyRequested_; });
        }
    }

    bool constructed_ = false;
    bool destroyRequested_ = false;
    std::condition_variable cv_;
    std::mutex mutex_;
    std::thread thread_;
};

std::mutex pyStateMutex;
// A plain pointer, deleted by towfmuOnUnload only: no static destructor of its own. (A static
// std::shared_ptr is destroyed by exit()'s handlers, before the library's destructor function runs,
// when the library stays loaded to the end, as it does built by zig with -z nodelete; the
// destructor function then released it a second time and corrupted the heap.)
PyState* pyState = nullptr;

// ---- the GIL, with a thread state kept per host thread ----

// Whether this thread holds the PyGILState reference taken on its first call. It is never given
// back: a thread that ends leaves its thread state to the interpreter (freed at finalisation). Giving
// it back from a thread_local destructor would race with the interpreter's finalisation at exit
// (a thread that takes the GIL then is ended by Python inside the destructor).
struct ThreadPin
{
    bool pinned = false;
};

thread_local ThreadPin threadPin;

class Gil
{
public:
    Gil()
    {
        if (!threadPin.pinned) {
            first_ = true;
            state_ = PyGILState_Ensure();
            threadPin.pinned = true;
        } else {
            state_ = PyGILState_Ensure();
        }
    }
    ~Gil()
    {
        if (first_) {
            // Keep the reference taken by the first Ensure: release the GIL only.
            if (state_ == PyGILState_UNLOCKED) PyEval_SaveThread();
        } else {
            PyGILState_Release(state_);
        }
    }
    Gil(const Gil&) = delete;
    Gil& operator=(const Gil&) = delete;

private:
    bool first_ = false;
    PyGILState_STATE state_;
};

// ---- logging ----

class Logger
{
public:
    Logger(std::string instanceName, const fmi2CallbackFunctions* functions, bool on)
        : name_(std::move(instanceName))
        , on_(on)
    {
        if (functions != nullptr) {
            callback_ = functions->logger;
            environment_ = functions->componentEnvironment;
        }
    }

    void setDebugLogging(bool on, std::vector<std::string> categories)
    {
        on_ = on;
        categories_ = std::move(categories);
    }

    void log(fmi2Status s, const char* category, const char* message) const
    {
        if (callback_ == nullptr) return;
        if (s < fmi2Warning) {
            if (!on_) return;
            if (!categories_.empty() &&
                std::find(categories_.begin(), categories_.end(), std::string(category ? category : "")) ==
                    categories_.end()) {
                return;
            }
        }
        // The message is the format string (as every FMU does; hosts calling through ctypes cannot
        // read variadic arguments), with its % signs doubled.
        std::string text;
        for (const char* p = message; p && *p; ++p) {
            text += *p;
            if (*p == '%') text += '%';
        }
        callback_(environment_, name_.c_str(), s, category, text.c_str());
    }

private:
    std::string name_;
    bool on_;
    std::vector<std::string> categories_;
    fmi2CallbackLogger callback_ = nullptr;
    fmi2ComponentEnvironment environment_ = nullptr;
};

const char* categoryOf(fmi2Status s)
{
    switch (s) {
        case fmi2Warning: return "logStatusWarning";
        case fmi2Discard: return "logStatusDiscard";
        case fmi2Error: return "logStatusError";
        case fmi2Fatal: return "logStatusFatal";
        default: return "logAll";
    }
}

std::string percentDecode(const std::string& s)
{
    std::string out;
    for (std::size_t i = 0; i < s.size(); ++i) {
        if (s[i] == '%' && i + 2 < s.size() && std::isxdigit(static_cast<unsigned char>(s[i + 1])) &&
            std::isxdigit(static_cast<unsigned char>(s[i + 2]))) {
            out += static_cast<char>(std::stoi(s.substr(i + 1, 2), nullptr, 16));
            i += 2;
        } else {
            out += s[i];
        }
    }
    return out;
}

std::string resourcePath(const char* location)
{
    std::string r = location ? location : "";
    if (r.rfind("file:///", 0) == 0) {
        r = r.substr(7);
    } else if (r.rfind("file://", 0) == 0) {
        r = r.substr(7);
    } else if (r.rfind("file:", 0) == 0) {
        r = r.substr(5);
    }
    r = percentDecode(r);
    while (r.size() > 1 && r.back() == '/') r.pop_back();
    return r;
}

// The text of the pending Python exception (cleared), for a log message.
std::string fetchException()
{
    PyObject *type, *value, *traceback;
    PyErr_Fetch(&type, &value, &traceback);
    std::string text = "unknown Python error";
    PyObject* shown = value ? value : type;
    if (shown != nullptr) {
        PyObject* repr = PyObject_Repr(shown);
        if (repr != nullptr) {
            const char* c = utf8(repr);
            if (c != nullptr) text = c;
            Py_DECREF(repr);
        }
    }
    PyErr_Clear();
    Py_XDECREF(type);
    Py_XDECREF(value);
    Py_XDECREF(traceback);
    return text;
}

// The slave class: in the module named by slavemodule.txt, the class with Fmi2Slave deepest in its MRO.
PyObject* findClass(const std::string& moduleName, std::string& why)
{
    PyObject* module = PyImport_ImportModule(moduleName.c_str());
    if (module == nullptr) {
        why = "cannot import " + moduleName + ": " + fetchException();
        return nullptr;
    }
    PyObject* dict = PyModule_GetDict(module); // borrowed
    PyObject *key, *value, *found = nullptr;
    Py_ssize_t pos = 0, deepest = 0;
    while (PyDict_Next(dict, &pos, &key, &value)) {
        if (!PyType_Check(value)) continue;
        PyObject* mro = PyObject_GetAttrString(value, "__mro__"); // a new reference (a tuple)
        if (mro == nullptr || !PyTuple_Check(mro)) {
            PyErr_Clear();
            Py_XDECREF(mro);
            continue;
        }
        for (Py_ssize_t i = 1; i < PyTuple_Size(mro); ++i) {
            PyObject* base = PyTuple_GetItem(mro, i); // borrowed
            PyObject* name = PyObject_GetAttrString(base, "__name__");
            const char* text = (name != nullptr && PyUnicode_Check(name)) ? utf8(name) : nullptr;
            if (text != nullptr && std::strcmp(text, "Fmi2Slave") == 0 && i > deepest) {
                deepest = i;
                found = value;
            }
            Py_XDECREF(name);
            PyErr_Clear();
        }
        Py_DECREF(mro);
    }
    Py_XINCREF(found);
    Py_DECREF(module);
    if (found == nullptr) why = "no subclass of Fmi2Slave in " + moduleName;
    return found;
}

// ---- one instance ----

enum Method
{
    SETUP,
    ENTER,
    EXIT,
    TERMINATE,
    DO_STEP,
    GET_REAL,
    SET_REAL,
    GET_INTEGER,
    SET_INTEGER,
    GET_BOOLEAN,
    SET_BOOLEAN,
    GET_STRING,
    SET_STRING,
    GET_STATE,
    SET_STATE,
    N_METHODS
};

const char* const methodNames[N_METHODS] = {"setup_experiment", "enter_initialization_mode",
    "exit_initialization_mode", "terminate", "do_step", "get_real", "set_real", "get_integer", "set_integer",
    "get_boolean", "set_boolean", "get_string", "set_string", "_get_fmu_state", "_set_fmu_state"};

class Instance
{
public:
    Instance(std::string name, std::string resources, bool visible, std::unique_ptr<Logger> logger)
        : name_(std::move(name))
        , resources_(std::move(resources))
        , visible_(visible)
        , logger(std::move(logger))
    { }

    // Under the GIL.
    bool create(std::string& why)
    {
        if (cls_ == nullptr) {
            PyObject* sysPath = PySys_GetObject("path"); // borrowed
            PyObject* dir = PyUnicode_FromString(resources_.c_str());
            if (sysPath == nullptr || dir == nullptr) {
                Py_XDECREF(dir);
                why = "no sys.path: " + fetchException();
                return false;
            }
            int present = PySequence_Contains(sysPath, dir);
            if (present == 0) PyList_Insert(sysPath, 0, dir);
            Py_DECREF(dir);
            std::string moduleName;
            std::ifstream file(resources_ + "/slavemodule.txt");
            std::getline(file, moduleName);
            if (moduleName.empty()) {
                why = "no slavemodule.txt in " + resources_;
                return false;
            }
            cls_ = findClass(moduleName, why);
            if (cls_ == nullptr) return false;
            toBytes_ = PyObject_GetAttrString(cls_, "_fmu_state_to_bytes");
            fromBytes_ = PyObject_GetAttrString(cls_, "_fmu_state_from_bytes");
            if (toBytes_ == nullptr || fromBytes_ == nullptr) PyErr_Clear();
        }
        release();
        PyObject* args = PyTuple_New(0);
        PyObject* kwargs = Py_BuildValue("{ss,ss,si,si,sO}", "instance_name", name_.c_str(), "resources",
            resources_.c_str(), "logger", 0, "visible", visible_ ? 1 : 0, "fmi_status", Py_True);
        instance_ = PyObject_Call(cls_, args, kwargs);
        Py_DECREF(args);
        Py_DECREF(kwargs);
        if (instance_ == nullptr) {
            why = "the slave's constructor failed: " + fetchException();
            return false;
        }
        for (int m = 0; m < N_METHODS; ++m) {
            methods_[m] = PyObject_GetAttrString(instance_, methodNames[m]);
            if (methods_[m] == nullptr) {
                why = std::string("the slave has no ") + methodNames[m] + ": " + fetchException();
                return false;
            }
        }
        queue_ = PyObject_CallMethod(instance_, "_get_log_queue", nullptr);
        if (queue_ == nullptr || !PyList_Check(queue_)) {
            why = "the slave has no log queue: " + fetchException();
            return false;
        }
        broken_ = false;
        return true;
    }

    // Under the GIL.
    void release()
    {
        for (auto& m : methods_) Py_CLEAR(m);
        Py_CLEAR(queue_);
        Py_CLEAR(instance_);
        clearStrings();
        clearVrCache();
    }

    void destroy()
    {
        Py_CLEAR(toBytes_);
        Py_CLEAR(fromBytes_);
        Py_CLEAR(cls_);
        release();
    }

    // Pass the slave's queued log messages to the host (under the GIL).
    void flushLog() const
    {
        if (queue_ == nullptr) return;
        Py_ssize_t n = PyList_Size(queue_);
        if (n == 0) return;
        for (Py_ssize_t i = 0; i < n; ++i) {
            PyObject* msg = PyList_GetItem(queue_, i); // borrowed
            PyObject* status = PyObject_GetAttrString(msg, "status");
            PyObject* category = PyObject_GetAttrString(msg, "category");
            PyObject* text = PyObject_GetAttrString(msg, "msg");
            long s = status ? PyLong_AsLong(status) : static_cast<long>(fmi2Error);
            if (s < fmi2OK || s > fmi2Pending) s = fmi2Error;
            const char* c = (category && PyUnicode_Check(category)) ? utf8(category) : nullptr;
            const char* t = (text && PyUnicode_Check(text)) ? utf8(text) : nullptr;
            if (PyErr_Occurred()) PyErr_Clear();
            logger->log(static_cast<fmi2Status>(s), c ? c : categoryOf(static_cast<fmi2Status>(s)),
                t ? t : "(a log message that is not a string)");
            Py_XDECREF(status);
            Py_XDECREF(category);
            Py_XDECREF(text);
        }
        PyList_SetSlice(queue_, 0, n, nullptr);
    }

    // The status of a call's result; logs and marks the instance broken when Python raised.
    fmi2Status statusOf(PyObject* result, const char* call)
    {
        if (result == nullptr) {
            flushLog();
            return exceptionStatus(call);
        }
        fmi2Status s = fmi2OK;
        if (PyBool_Check(result)) {
            s = result == Py_True ? fmi2OK : fmi2Discard;
        } else if (PyLong_Check(result)) {
            long v = PyLong_AsLong(result);
            s = (v >= fmi2OK && v <= fmi2Fatal) ? static_cast<fmi2Status>(v) : fmi2Error;
        } else if (result != Py_None) {
            s = fmi2Error;
            logger->log(fmi2Error, "logStatusError", (std::string(call) + ": the slave returned no status").c_str());
        }
        Py_DECREF(result);
        flushLog();
        return s;
    }

    fmi2Status exceptionStatus(const char* call)
    {
        if (PyErr_ExceptionMatches(PyExc_KeyboardInterrupt)) {
            PyErr_Clear();
            logger->log(fmi2Error, "logStatusError",
                (std::string(call) + ": interrupted (KeyboardInterrupt) on entry to the FMU's Python code; "
                                     "the interrupt is passed on to the host").c_str());
            PyErr_SetInterrupt();
            return fmi2Error;
        }
        std::string text = fetchException();
        logger->log(fmi2Fatal, "logStatusFatal",
            (std::string(call) + ": a Python exception escaped the FMU: " + text +
                "; the instance can only be freed (or reset)").c_str());
        broken_ = true;
        return fmi2Fatal;
    }

    bool refuseBroken(const char* call) const
    {
        if (!broken_) return false;
        logger->log(fmi2Error, "logStatusError",
            (std::string(call) + ": refused: this instance failed with fmi2Fatal; only fmi2FreeInstance "
                                 "(or fmi2Reset) may be called").c_str());
        return true;
    }

    PyObject* method(Method m) const { return methods_[m]; }

    // The value references as a tuple (a new reference): the same tuple object as long as the
    // host passes the same references, so that the slave can recognise them by identity.
    PyObject* vrTuple(Method m, const fmi2ValueReference vr[], size_t nvr)
    {
        auto& slots = vrCache_[m];
        for (auto& slot : slots) {
            if (slot.tuple != nullptr && slot.vr.size() == nvr &&
                std::memcmp(slot.vr.data(), vr, nvr * sizeof(fmi2ValueReference)) == 0) {
                Py_INCREF(slot.tuple);
                return slot.tuple;
            }
        }
        PyObject* tuple = PyTuple_New(static_cast<Py_ssize_t>(nvr));
        for (size_t i = 0; i < nvr; ++i) PyTuple_SetItem(tuple, static_cast<Py_ssize_t>(i), PyLong_FromUnsignedLong(vr[i]));
        auto& slot = slots[nextSlot_[m]];
        nextSlot_[m] = (nextSlot_[m] + 1) % VR_SLOTS;
        Py_XDECREF(slot.tuple);
        slot.tuple = tuple;
        slot.vr.assign(vr, vr + nvr);
        Py_INCREF(tuple);
        return tuple;
    }

    void clearVrCache()
    {
        for (auto& slots : vrCache_) {
            for (auto& slot : slots) {
                Py_CLEAR(slot.tuple);
                slot.vr.clear();
            }
        }
    }

    // Calls a getter; fills `out` through `convert` (false: not a value of the type).
    template<typename T, typename Convert>
    fmi2Status get(Method m, const char* call, const fmi2ValueReference vr[], size_t nvr, T out[], Convert convert)
    {
        if (refuseBroken(call)) return fmi2Error;
        if (nvr == 0) return fmi2OK;
        Gil gil;
        PyObject* vrs = vrTuple(m, vr, nvr);
        PyObject* result = call1(methods_[m], vrs);
        Py_DECREF(vrs);
        if (result == nullptr || (PyLong_Check(result) && !PyBool_Check(result))) return statusOf(result, call);
        fmi2Status s = fmi2OK;
        // The slave returns a list (or another sequence): its items, borrowed from a list.
        PyObject* seq = PyList_Check(result) ? Py_NewRef(result) : PySequence_List(result);
        if (seq == nullptr || PyList_Size(seq) != static_cast<Py_ssize_t>(nvr)) {
            PyErr_Clear();
            s = fmi2Error;
        } else {
            for (size_t i = 0; i < nvr; ++i) {
                if (!convert(PyList_GetItem(seq, static_cast<Py_ssize_t>(i)), out[i])) {
                    PyErr_Clear();
                    s = fmi2Error;
                    break;
                }
            }
        }
        Py_XDECREF(seq);
        Py_DECREF(result);
        if (s != fmi2OK) {
            logger->log(s, "logStatusError", (std::string(call) + ": the slave returned values of the wrong "
                                                                  "number or type").c_str());
        }
        flushLog();
        return s;
    }

    template<typename Convert>
    fmi2Status set(Method m, const char* call, const fmi2ValueReference vr[], size_t nvr, Convert convert)
    {
        if (refuseBroken(call)) return fmi2Error;
        if (nvr == 0) return fmi2OK;
        Gil gil;
        PyObject* vrs = vrTuple(m, vr, nvr);
        PyObject* values = PyList_New(static_cast<Py_ssize_t>(nvr));
        for (size_t i = 0; i < nvr; ++i) PyList_SetItem(values, static_cast<Py_ssize_t>(i), convert(i));
        PyObject* args[2] = {vrs, values};
        PyObject* result = callN(methods_[m], args, 2);
        Py_DECREF(vrs);
        Py_DECREF(values);
        return statusOf(result, call);
    }

    fmi2Status call0(Method m, const char* call)
    {
        if (refuseBroken(call)) return fmi2Error;
        Gil gil;
        return statusOf(PyObject_CallNoArgs(methods_[m]), call);
    }

    void clearStrings()
    {
        for (auto* s : strings_) Py_XDECREF(s);
        strings_.clear();
    }

    std::vector<PyObject*> strings_; // the bytes behind the last fmi2GetString's pointers
    PyObject* toBytes_ = nullptr;
    PyObject* fromBytes_ = nullptr;
    bool broken_ = false;
    bool wantsToTerminate = false;
    double lastSuccessfulTime = 0.0;

private:
    std::string name_;
    std::string resources_;
    bool visible_;
    PyObject* cls_ = nullptr;
    PyObject* instance_ = nullptr;
    PyObject* queue_ = nullptr;
    PyObject* methods_[N_METHODS] = {};
    static constexpr int VR_SLOTS = 4;
    struct VrSlot
    {
        std::vector<fmi2ValueReference> vr;
        PyObject* tuple = nullptr;
    };
    VrSlot vrCache_[N_METHODS][VR_SLOTS];
    int nextSlot_[N_METHODS] = {};

public:
    std::unique_ptr<Logger> logger;
};

Instance* instanceOf(fmi2Component c) { return static_cast<Instance*>(c); }

bool toDouble(PyObject* o, fmi2Real& out)
{
    out = PyFloat_AsDouble(o);
    return !(out == -1.0 && PyErr_Occurred());
}

bool toInteger(PyObject* o, fmi2Integer& out)
{
    long v = PyLong_AsLong(o);
    if (v == -1 && PyErr_Occurred()) return false;
    out = static_cast<fmi2Integer>(v);
    return true;
}

bool toBoolean(PyObject* o, fmi2Boolean& out)
{
    int v = PyObject_IsTrue(o);
    if (v < 0) return false;
    out = v ? fmi2True : fmi2False;
    return true;
}

} // namespace

extern "C" {

const char* fmi2GetTypesPlatform() { return fmi2TypesPlatform; }

const char* fmi2GetVersion() { return "2.0"; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String /*fmuGUID*/,
    fmi2String fmuResourceLocation, const fmi2CallbackFunctions* functions, fmi2Boolean visible,
    fmi2Boolean loggingOn)
{
    auto logger = std::make_unique<Logger>(instanceName ? instanceName : "", functions, loggingOn == fmi2True);
    if (fmuType != fmi2CoSimulation) {
        logger->log(fmi2Error, "logStatusError", "fmi2Instantiate: this FMU is for co-simulation only");
        return nullptr;
    }
    try {
        {
            auto const lock = std::lock_guard{pyStateMutex};
            if (pyState == nullptr) pyState = new PyState();
        }
        auto instance = std::make_unique<Instance>(
            instanceName ? instanceName : "", resourcePath(fmuResourceLocation), visible == fmi2True, std::move(logger));
        std::string why;
        bool ok;
        {
            Gil gil;
            ok = instance->create(why);
            if (!ok) {
                instance->flushLog();
                instance->destroy();
            }
        }
        if (!ok) {
            instance->logger->log(fmi2Fatal, "logStatusFatal", ("fmi2Instantiate: " + why).c_str());
            return nullptr;
        }
        return instance.release();
    } catch (const std::exception& e) {
        if (logger) logger->log(fmi2Fatal, "logStatusFatal", e.what());
        return nullptr;
    }
}

void fmi2FreeInstance(fmi2Component c)
{
    if (c == nullptr) return;
    auto* instance = instanceOf(c);
    {
        Gil gil;
        instance->destroy();
    }
    delete instance;
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
    const fmi2String categories[])
{
    if (c == nullptr) return fmi2Error;
    std::vector<std::string> list;
    for (size_t i = 0; i < nCategories; ++i) {
        if (categories[i] != nullptr) list.emplace_back(categories[i]);
    }
    instanceOf(c)->logger->setDebugLogging(loggingOn == fmi2True, std::move(list));
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
    fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    if (c == nullptr) return fmi2Error;
    auto* in = instanceOf(c);
    if (in->refuseBroken("fmi2SetupExperiment")) return fmi2Error;
    Gil gil;
    PyObject* start = PyFloat_FromDouble(startTime);
    PyObject* stop = stopTimeDefined ? PyFloat_FromDouble(stopTime) : Py_NewRef(Py_None);
    PyObject* tol = toleranceDefined ? PyFloat_FromDouble(tolerance) : Py_NewRef(Py_None);
    PyObject* args[3] = {start, stop, tol};
    PyObject* result = callN(in->method(SETUP), args, 3);
    Py_DECREF(start);
    Py_DECREF(stop);
    Py_DECREF(tol);
    fmi2Status s = in->statusOf(result, "fmi2SetupExperiment");
    if (s == fmi2OK) in->lastSuccessfulTime = startTime;
    return s;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    return c ? instanceOf(c)->call0(ENTER, "fmi2EnterInitializationMode") : fmi2Error;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    return c ? instanceOf(c)->call0(EXIT, "fmi2ExitInitializationMode") : fmi2Error;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    return c ? instanceOf(c)->call0(TERMINATE, "fmi2Terminate") : fmi2Error;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    if (c == nullptr) return fmi2Error;
    auto* in = instanceOf(c);
    Gil gil;
    std::string why;
    in->wantsToTerminate = false;
    if (!in->create(why)) {
        in->flushLog();
        in->broken_ = true;
        in->logger->log(fmi2Fatal, "logStatusFatal", ("fmi2Reset: " + why).c_str());
        return fmi2Fatal;
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
    fmi2Boolean /*noSetFMUStatePriorToCurrentPoint*/)
{
    if (c == nullptr) return fmi2Error;
    auto* in = instanceOf(c);
    if (in->refuseBroken("fmi2DoStep")) return fmi2Error;
    fmi2Status s;
    {
        Gil gil;
        PyObject* t = PyFloat_FromDouble(currentCommunicationPoint);
        PyObject* h = PyFloat_FromDouble(communicationStepSize);
        PyObject* args[2] = {t, h};
        PyObject* result = callN(in->method(DO_STEP), args, 2);
        Py_DECREF(t);
        Py_DECREF(h);
        s = in->statusOf(result, "fmi2DoStep");
    }
    if (s == fmi2OK || s == fmi2Warning) {
        in->lastSuccessfulTime = currentCommunicationPoint + communicationStepSize;
    } else if (s == fmi2Discard) {
        in->wantsToTerminate = true;
    }
    return s;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    if (c == nullptr) return fmi2Error;
    instanceOf(c)->logger->log(fmi2Error, "logStatusError", "fmi2CancelStep: not supported (doStep is synchronous)");
    return fmi2Error;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    return c ? instanceOf(c)->get(GET_REAL, "fmi2GetReal", vr, nvr, value, toDouble) : fmi2Error;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    return c ? instanceOf(c)->get(GET_INTEGER, "fmi2GetInteger", vr, nvr, value, toInteger) : fmi2Error;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    return c ? instanceOf(c)->get(GET_BOOLEAN, "fmi2GetBoolean", vr, nvr, value, toBoolean) : fmi2Error;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    if (c == nullptr) return fmi2Error;
    auto* in = instanceOf(c);
    auto toString = [in](PyObject* o, fmi2String& out) {
        PyObject* b = PyUnicode_Check(o) ? PyUnicode_AsUTF8String(o) : nullptr;
        if (b == nullptr) return false;
        in->strings_.push_back(b);
        out = PyBytes_AsString(b);
        return true;
    };
    {
        Gil gil;
        in->clearStrings();
    }
    return in->get(GET_STRING, "fmi2GetString", vr, nvr, value, toString);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    return c ? instanceOf(c)->set(SET_REAL, "fmi2SetReal", vr, nvr, [value](size_t i) {
        return PyFloat_FromDouble(value[i]);
    })
             : fmi2Error;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    return c ? instanceOf(c)->set(SET_INTEGER, "fmi2SetInteger", vr, nvr, [value](size_t i) {
        return PyLong_FromLong(value[i]);
    })
             : fmi2Error;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    return c ? instanceOf(c)->set(SET_BOOLEAN, "fmi2SetBoolean", vr, nvr, [value](size_t i) {
        return PyBool_FromLong(value[i]);
    })
             : fmi2Error;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    return c ? instanceOf(c)->set(SET_STRING, "fmi2SetString", vr, nvr, [value](size_t i) {
        return PyUnicode_FromString(value[i] ? value[i] : "");
    })
             : fmi2Error;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* state)
{
    if (c == nullptr || state == nullptr) return fmi2Error;
    auto* in = instanceOf(c);
    if (in->refuseBroken("fmi2GetFMUstate")) return fmi2Error;
    Gil gil;
    PyObject* result = PyObject_CallNoArgs(in->method(GET_STATE));
    if (result == nullptr) return in->statusOf(result, "fmi2GetFMUstate");
    if (result == Py_None) {
        Py_DECREF(result);
        in->flushLog();
        return fmi2Error;
    }
    // FMI 2.0: a state given back to fmi2GetFMUstate is overwritten (here: replaced).
    Py_XDECREF(reinterpret_cast<PyObject*>(*state));
    *state = result;
    in->flushLog();
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    if (c == nullptr) return fmi2Error;
    auto* in = instanceOf(c);
    if (in->refuseBroken("fmi2SetFMUstate")) return fmi2Error;
    if (state == nullptr) {
        in->logger->log(fmi2Error, "logStatusError", "fmi2SetFMUstate: refused: no FMU state (NULL)");
        return fmi2Error;
    }
    Gil gil;
    PyObject* result = call1(in->method(SET_STATE), reinterpret_cast<PyObject*>(state));
    return in->statusOf(result, "fmi2SetFMUstate");
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* state)
{
    if (c == nullptr || state == nullptr) return fmi2Error;
    Gil gil;
    Py_XDECREF(reinterpret_cast<PyObject*>(*state));
    *state = nullptr;
    return fmi2OK;
}

namespace
{
// The state's bytes (a new reference), or nullptr with the error logged.
PyObject* stateBytes(Instance* in, fmi2FMUstate state, const char* call)
{
    if (in->toBytes_ == nullptr || state == nullptr) {
        in->logger->log(fmi2Error, "logStatusError", (std::string(call) + ": refused: no FMU state").c_str());
        return nullptr;
    }
    PyObject* bytes = call1(in->toBytes_, reinterpret_cast<PyObject*>(state));
    if (bytes == nullptr || !PyBytes_Check(bytes) || PyBytes_Size(bytes) == 0) {
        if (PyErr_Occurred()) PyErr_Clear();
        Py_XDECREF(bytes);
        in->logger->log(fmi2Error, "logStatusError", (std::string(call) + ": the state cannot be serialized").c_str());
        return nullptr;
    }
    return bytes;
}
} // namespace

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t* size)
{
    if (c == nullptr || size == nullptr) return fmi2Error;
    auto* in = instanceOf(c);
    Gil gil;
    PyObject* bytes = stateBytes(in, state, "fmi2SerializedFMUstateSize");
    if (bytes == nullptr) return fmi2Error;
    *size = static_cast<size_t>(PyBytes_Size(bytes));
    Py_DECREF(bytes);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte serializedState[], size_t size)
{
    if (c == nullptr || serializedState == nullptr) return fmi2Error;
    auto* in = instanceOf(c);
    Gil gil;
    PyObject* bytes = stateBytes(in, state, "fmi2SerializeFMUstate");
    if (bytes == nullptr) return fmi2Error;
    if (static_cast<size_t>(PyBytes_Size(bytes)) > size) {
        Py_DECREF(bytes);
        in->logger->log(fmi2Error, "logStatusError", "fmi2SerializeFMUstate: refused: the buffer is too small");
        return fmi2Error;
    }
    std::memcpy(serializedState, PyBytes_AsString(bytes), static_cast<size_t>(PyBytes_Size(bytes)));
    Py_DECREF(bytes);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
    fmi2FMUstate* state)
{
    if (c == nullptr || state == nullptr || serializedState == nullptr) return fmi2Error;
    auto* in = instanceOf(c);
    Gil gil;
    PyObject* bytes = PyBytes_FromStringAndSize(serializedState, static_cast<Py_ssize_t>(size));
    PyObject* result = (bytes && in->fromBytes_) ? call1(in->fromBytes_, bytes) : nullptr;
    Py_XDECREF(bytes);
    if (result == nullptr || result == Py_None) {
        if (PyErr_Occurred()) PyErr_Clear();
        Py_XDECREF(result);
        in->logger->log(fmi2Error, "logStatusError", "fmi2DeSerializeFMUstate: refused: not a state of this FMU");
        return fmi2Error;
    }
    Py_XDECREF(reinterpret_cast<PyObject*>(*state));
    *state = result;
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference[], size_t,
    const fmi2ValueReference[], size_t, const fmi2Real[], fmi2Real[])
{
    if (c) instanceOf(c)->logger->log(fmi2Error, "logStatusError", "fmi2GetDirectionalDerivative: not supported");
    return fmi2Error;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference[], size_t, const fmi2Integer[],
    const fmi2Real[])
{
    if (c) instanceOf(c)->logger->log(fmi2Error, "logStatusError", "fmi2SetRealInputDerivatives: not supported");
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference[], size_t, const fmi2Integer[],
    fmi2Real[])
{
    if (c) instanceOf(c)->logger->log(fmi2Error, "logStatusError", "fmi2GetRealOutputDerivatives: not supported");
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind, fmi2Status*)
{
    if (c) instanceOf(c)->logger->log(fmi2Discard, "logStatusDiscard", "fmi2GetStatus: not supported");
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real* value)
{
    if (c == nullptr || value == nullptr) return fmi2Error;
    if (s == fmi2LastSuccessfulTime) {
        *value = instanceOf(c)->lastSuccessfulTime;
        return fmi2OK;
    }
    instanceOf(c)->logger->log(fmi2Discard, "logStatusDiscard", "fmi2GetRealStatus: not supported for this kind");
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind, fmi2Integer*)
{
    if (c) instanceOf(c)->logger->log(fmi2Discard, "logStatusDiscard", "fmi2GetIntegerStatus: not supported");
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean* value)
{
    if (c == nullptr || value == nullptr) return fmi2Error;
    if (s == fmi2Terminated) {
        *value = instanceOf(c)->wantsToTerminate ? fmi2True : fmi2False;
        return fmi2OK;
    }
    instanceOf(c)->logger->log(fmi2Discard, "logStatusDiscard", "fmi2GetBooleanStatus: not supported for this kind");
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind, fmi2String*)
{
    if (c) instanceOf(c)->logger->log(fmi2Discard, "logStatusDiscard", "fmi2GetStringStatus: not supported");
    return fmi2Discard;
}

} // extern "C"

// The interpreter thread ends when the library is unloaded (as pythonfmu).
__attribute__((destructor)) static void towfmuOnUnload()
{
    delete pyState;
    pyState = nullptr;
}
