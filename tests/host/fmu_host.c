/* fmu_host: a minimal FMI 2.0 / FMI 3.0 co-simulation importer written in C.
 *
 * The second, non-Python importer of the test suite: it loads an extracted FMU with dlopen, drives it through the
 * co-simulation calling sequence of its FMI version and checks results, so that the FMUs are shown to work without
 * fmpy or any Python in the process. From modelDescription.xml it needs only the FMI version, the GUID
 * (instantiation token), the model identifier and each variable's name, value reference, type and causality,
 * which it reads with a small scanner of start tags (it is not a general XML parser).
 *
 * Build (from the repository root):
 *   cc -std=c99 -Wall -Wextra -Werror -O2 -I fmus/fmi tests/host/fmu_host.c -o fmu_host -ldl -lm
 *
 * Usage: fmu_host EXTRACTED_DIR [options]   (fmu_host --help lists them)
 * Exit status: 0 ok, 1 check failed or FMU error, 2 usage or load error. */
#define _POSIX_C_SOURCE 200809L
#define _XOPEN_SOURCE 700 /* realpath */

#include <dlfcn.h>
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2.h"
#include "fmi3.h"

enum { EXIT_OK, EXIT_FAIL, EXIT_USAGE };
#define MAX_ITEMS 256

static const char *usage_text =
    "usage: fmu_host EXTRACTED_DIR [options]\n"
    "  EXTRACTED_DIR         an unzipped FMI 2.0 or 3.0 FMU (modelDescription.xml, the binary in binaries/)\n"
    "  --set NAME=VALUE      set a parameter before initialization (structural ones in FMI 3 Configuration Mode)\n"
    "  --input NAME=VALUE    set a Real input before every step\n"
    "  --stop T              stop time [s] (default 1.0)\n"
    "  --step H              communication step size [s] (default 1e-3)\n"
    "  --tolerance RTOL      relative tolerance passed to the FMU at initialization (default: none, the FMU's own)\n"
    "  --in FILE.csv         Real inputs over time (FMI cross-check _in.csv: a \"time\" column, then input names),\n"
    "                        interpolated linearly at each communication point, held beyond the ends\n"
    "  --out FILE.csv        write time and every Real output at every communication point (cross-check CSV)\n"
    "  --expect NAME>=VALUE  check the final value (also NAME<=VALUE)\n"
    "  --expect-init-error   expect the FMU to refuse the parameters (a setter or initialization returns Error\n"
    "                        or worse) together with a log message\n"
    "  --print NAME          print \"NAME = value\" at the end\n"
    "  --list                list the variables of modelDescription.xml and exit\n"
    "exit status: 0 ok, 1 check failed or FMU error, 2 usage or load error\n";

static void *xalloc(size_t n) {
    void *p = calloc(1, n ? n : 1);
    if (!p) {
        fprintf(stderr, "fmu_host: out of memory\n");
        exit(EXIT_USAGE);
    }
    return p;
}

static const char *status_name(int s) {
    static const char *const names[] = {"OK", "Warning", "Discard", "Error", "Fatal", "Pending"};
    return s >= 0 && s <= 5 ? names[s] : "(illegal status)";
}

/* ------------------------------------------------------------------------ */
/* modelDescription.xml                                                     */

typedef enum { T_REAL, T_INTEGER, T_UINT64, T_BOOLEAN, T_OTHER } VarType;

typedef struct {
    char name[256], causality[32];
    unsigned vr;
    VarType type;
} Variable;

typedef struct {
    int version; /* 2 or 3 */
    char guid[128], identifier[128];
    Variable *vars;
    size_t nvars;
} ModelDescription;

/* Value of attribute `name` in the start tag at tag (up to its '>'), entity-decoded into out; 0 if absent. */
static int attribute(const char *tag, const char *name, char *out, size_t size) {
    const size_t n = strlen(name);
    for (const char *p = tag; *p && *p != '>'; p++) {
        if (p[-1] != ' ' && p[-1] != '\n' && p[-1] != '\t') continue;
        if (strncmp(p, name, n) != 0 || p[n] != '=' || (p[n + 1] != '"' && p[n + 1] != '\'')) continue;
        const char quote = p[n + 1];
        size_t o = 0;
        for (p += n + 2; *p && *p != quote && o + 1 < size; p++) {
            static const char *const entities[][2] = {{"&amp;", "&"}, {"&lt;", "<"}, {"&gt;", ">"},
                                                       {"&quot;", "\""}, {"&apos;", "'"}};
            size_t e = 0;
            while (e < 5 && strncmp(p, entities[e][0], strlen(entities[e][0])) != 0) e++;
            out[o++] = e < 5 ? entities[e][1][0] : *p;
            if (e < 5) p += strlen(entities[e][0]) - 1;
        }
        out[o] = 0;
        return 1;
    }
    return 0;
}

static int is_element(const char *tag, const char *name) {
    const size_t n = strlen(name);
    return strncmp(tag, name, n) == 0 && (tag[n] == ' ' || tag[n] == '>' || tag[n] == '/' || tag[n] == '\n');
}

static VarType type_of(const char *tag) {
    if (is_element(tag, "Real") || is_element(tag, "Float64")) return T_REAL;
    if (is_element(tag, "Integer") || is_element(tag, "Int32")) return T_INTEGER;
    if (is_element(tag, "UInt64")) return T_UINT64;
    if (is_element(tag, "Boolean")) return T_BOOLEAN;
    return T_OTHER;
}

static char *read_text(const char *path) {
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    size_t size = 0, capacity = 1 << 16;
    char *text = xalloc(capacity + 1);
    for (size_t r; (r = fread(text + size, 1, capacity - size, f)) > 0;) {
        size += r;
        if (size == capacity) {
            char *bigger = realloc(text, 2 * capacity + 1);
            if (!bigger) exit(EXIT_USAGE);
            text = bigger, capacity *= 2;
        }
    }
    fclose(f);
    text[size] = 0;
    return text;
}

/* Every start tag in document order; ScalarVariable (FMI 2) takes its type from its first child element. */
static int md_read(const char *path, ModelDescription *md) {
    char *text = read_text(path), value[256];
    if (!text) {
        fprintf(stderr, "fmu_host: cannot read %s: %s\n", path, strerror(errno));
        return 0;
    }
    md->vars = xalloc(4096 * sizeof *md->vars);
    Variable *open = NULL; /* an FMI 2 ScalarVariable waiting for its type element */
    for (char *p = strchr(text, '<'); p; p = strchr(p + 1, '<')) {
        const char *tag = p + 1;
        if (strncmp(tag, "!--", 3) == 0) {
            char *end = strstr(tag, "-->");
            if (!end) break;
            p = end;
            continue;
        }
        if (is_element(tag, "fmiModelDescription")) {
            md->version = attribute(tag, "fmiVersion", value, sizeof value) ? atoi(value) : 0;
            if (!attribute(tag, "guid", md->guid, sizeof md->guid))
                attribute(tag, "instantiationToken", md->guid, sizeof md->guid);
        } else if (is_element(tag, "CoSimulation")) {
            attribute(tag, "modelIdentifier", md->identifier, sizeof md->identifier);
        } else if (open && type_of(tag) != T_OTHER) {
            open->type = type_of(tag);
            open = NULL;
        } else if ((is_element(tag, "ScalarVariable") || (md->version == 3 && type_of(tag) != T_OTHER) ||
                    (md->version == 3 && is_element(tag, "String"))) && md->nvars < 4096) {
            Variable *v = &md->vars[md->nvars];
            if (!attribute(tag, "name", v->name, sizeof v->name) || !attribute(tag, "valueReference", value, sizeof value)) {
                fprintf(stderr, "fmu_host: %s: a variable without name or valueReference\n", path);
                free(text);
                return 0;
            }
            v->vr = (unsigned)strtoul(value, NULL, 10);
            if (!attribute(tag, "causality", v->causality, sizeof v->causality)) strcpy(v->causality, "local");
            v->type = type_of(tag);
            if (is_element(tag, "ScalarVariable")) open = v;
            md->nvars++;
        }
    }
    free(text);
    if (md->version != 2 && md->version != 3) {
        fprintf(stderr, "fmu_host: %s: fmiVersion must be 2.0 or 3.0\n", path);
        return 0;
    }
    if (!md->guid[0] || !md->identifier[0]) {
        fprintf(stderr, "fmu_host: %s: no %s or no <CoSimulation modelIdentifier>: the FMU does not support "
                "co-simulation\n", path, md->version == 2 ? "guid" : "instantiationToken");
        return 0;
    }
    return 1;
}

static const Variable *md_find(const ModelDescription *md, const char *name) {
    for (size_t i = 0; i < md->nvars; i++)
        if (strcmp(md->vars[i].name, name) == 0) return &md->vars[i];
    return NULL;
}

/* ------------------------------------------------------------------------ */
/* The FMU through either API                                               */

#define PTR(ret, name, args) ret(*name) args;
typedef struct {
    FMI2_FUNCTIONS(PTR)
} Fmi2;
typedef struct {
    FMI3_FUNCTIONS(PTR)
} Fmi3;
typedef char fnptr_size[(sizeof(void *) == sizeof(void (*)(void))) ? 1 : -1];

typedef struct {
    int version;
    Fmi2 f2;
    Fmi3 f3;
    void *c;
    unsigned long messages; /* logged so far */
} Fmu;

static void print_message(int status, const char *category, const char *text) {
    fprintf(stderr, "[fmi%s %s] %s\n", status_name(status), category ? category : "", text ? text : "");
}

static void log_fmi2_message(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                 fmi2String message, ...) {
    (void)name;
    char text[4096];
    va_list ap;
    va_start(ap, message);
    vsnprintf(text, sizeof text, message ? message : "", ap);
    va_end(ap);
    ((Fmu *)env)->messages++;
    print_message(status, category, text);
}

static void log_fmi3_message(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    ((Fmu *)env)->messages++;
    print_message(status, category, message);
}

static int load(void *lib, const char *path, Fmu *fmu) {
#define LOAD2(ret, name, args) *(void **)(&fmu->f2.name) = dlsym(lib, #name);
#define LOAD3(ret, name, args) *(void **)(&fmu->f3.name) = dlsym(lib, #name);
    if (fmu->version == 2) {
        FMI2_FUNCTIONS(LOAD2)
    } else {
        FMI3_FUNCTIONS(LOAD3)
    }
    const int ok = fmu->version == 2 ? fmu->f2.fmi2Instantiate && fmu->f2.fmi2DoStep && fmu->f2.fmi2GetReal
                                     : fmu->f3.fmi3InstantiateCoSimulation && fmu->f3.fmi3DoStep &&
                                           fmu->f3.fmi3GetFloat64 && fmu->f3.fmi3SetUInt64;
    if (!ok) fprintf(stderr, "fmu_host: %s lacks a required FMI %d.0 function\n", path, fmu->version);
    return ok;
}

static int instantiate(Fmu *fmu, const ModelDescription *md, const char *resources) {
    if (fmu->version == 2) {
        static fmi2CallbackFunctions cb = {log_fmi2_message, calloc, free, NULL, NULL};
        cb.componentEnvironment = fmu;
        fmu->c = fmu->f2.fmi2Instantiate(md->identifier, fmi2CoSimulation, md->guid, resources, &cb, fmi2False,
                                         fmi2True);
    } else {
        fmu->c = fmu->f3.fmi3InstantiateCoSimulation(md->identifier, md->guid, resources, fmi3False, fmi3True,
                                                     fmi3False, fmi3False, NULL, 0, fmu, log_fmi3_message, NULL);
    }
    return fmu->c != NULL;
}

/* Set one variable to value (parsed from text for its type); returns the status. */
static int set_value(Fmu *fmu, const Variable *v, double value) {
    const fmi2ValueReference vr = v->vr;
    if (fmu->version == 2) {
        const fmi2Real r = value;
        const fmi2Integer i = (fmi2Integer)value;
        if (v->type == T_REAL) return fmu->f2.fmi2SetReal(fmu->c, &vr, 1, &r);
        if (v->type == T_BOOLEAN) return fmu->f2.fmi2SetBoolean(fmu->c, &vr, 1, &i);
        return fmu->f2.fmi2SetInteger(fmu->c, &vr, 1, &i);
    }
    const fmi3Float64 r = value;
    const fmi3Int32 i = (fmi3Int32)value;
    const fmi3Boolean b = value != 0.0;
    if (v->type == T_REAL) return fmu->f3.fmi3SetFloat64(fmu->c, &vr, 1, &r, 1);
    if (v->type == T_BOOLEAN) return fmu->f3.fmi3SetBoolean(fmu->c, &vr, 1, &b, 1);
    if (v->type == T_INTEGER) return fmu->f3.fmi3SetInt32(fmu->c, &vr, 1, &i, 1);
    /* a structural parameter: only in Configuration Mode */
    const fmi3UInt64 u = value < 0 ? 0 : (fmi3UInt64)value;
    int s = fmu->f3.fmi3EnterConfigurationMode(fmu->c);
    if (s <= fmi3Warning) s = fmu->f3.fmi3SetUInt64(fmu->c, &vr, 1, &u, 1);
    if (s <= fmi3Warning) s = fmu->f3.fmi3ExitConfigurationMode(fmu->c);
    return s;
}

static int get_value(Fmu *fmu, const Variable *v, double *out) {
    const fmi2ValueReference vr = v->vr;
    int s;
    if (fmu->version == 2) {
        fmi2Real r = 0;
        fmi2Integer i = 0;
        s = v->type == T_REAL      ? fmu->f2.fmi2GetReal(fmu->c, &vr, 1, &r)
            : v->type == T_BOOLEAN ? fmu->f2.fmi2GetBoolean(fmu->c, &vr, 1, &i)
                                   : fmu->f2.fmi2GetInteger(fmu->c, &vr, 1, &i);
        *out = v->type == T_REAL ? r : i;
        return s;
    }
    fmi3Float64 r = 0;
    fmi3Int32 i = 0;
    fmi3UInt64 u = 0;
    fmi3Boolean b = 0;
    s = v->type == T_REAL      ? fmu->f3.fmi3GetFloat64(fmu->c, &vr, 1, &r, 1)
        : v->type == T_BOOLEAN ? fmu->f3.fmi3GetBoolean(fmu->c, &vr, 1, &b, 1)
        : v->type == T_UINT64  ? fmu->f3.fmi3GetUInt64(fmu->c, &vr, 1, &u, 1)
                               : fmu->f3.fmi3GetInt32(fmu->c, &vr, 1, &i, 1);
    *out = v->type == T_REAL ? r : v->type == T_BOOLEAN ? b : v->type == T_UINT64 ? (double)u : i;
    return s;
}

/* fmi2SetupExperiment + Enter/ExitInitializationMode, or fmi3Enter/ExitInitializationMode. */
static int initialize(Fmu *fmu, double stop, double tolerance, const char **failed) {
    int s;
    const int has_tolerance = tolerance > 0;
    if (fmu->version == 2) {
        *failed = "fmi2SetupExperiment";
        s = fmu->f2.fmi2SetupExperiment(fmu->c, has_tolerance, tolerance, 0.0, fmi2True, stop);
        if (s <= fmi2Warning) *failed = "fmi2EnterInitializationMode", s = fmu->f2.fmi2EnterInitializationMode(fmu->c);
        if (s <= fmi2Warning) *failed = "fmi2ExitInitializationMode", s = fmu->f2.fmi2ExitInitializationMode(fmu->c);
        return s;
    }
    *failed = "fmi3EnterInitializationMode";
    s = fmu->f3.fmi3EnterInitializationMode(fmu->c, has_tolerance, tolerance, 0.0, fmi3True, stop);
    if (s <= fmi3Warning) *failed = "fmi3ExitInitializationMode", s = fmu->f3.fmi3ExitInitializationMode(fmu->c);
    return s;
}

static int do_step(Fmu *fmu, double t, double h) {
    if (fmu->version == 2) return fmu->f2.fmi2DoStep(fmu->c, t, h, fmi2True);
    fmi3Boolean event = 0, terminate = 0, early = 0;
    fmi3Float64 reached = 0;
    return fmu->f3.fmi3DoStep(fmu->c, t, h, fmi3True, &event, &terminate, &early, &reached);
}

static void finish(Fmu *fmu, int terminate) {
    if (!fmu->c) return;
    if (terminate) {
        const int s = fmu->version == 2 ? fmu->f2.fmi2Terminate(fmu->c) : fmu->f3.fmi3Terminate(fmu->c);
        if (s > fmi2Warning) fprintf(stderr, "fmu_host: Terminate returned %s\n", status_name(s));
    }
    if (fmu->version == 2) fmu->f2.fmi2FreeInstance(fmu->c);
    else fmu->f3.fmi3FreeInstance(fmu->c);
    fmu->c = NULL;
}

/* ------------------------------------------------------------------------ */
/* Options                                                                  */

typedef struct {
    const Variable *var;
    double value;
    int ge; /* --expect: 1 for >=, 0 for <= */
    const char *text;
} Item;

/* An input table (--in): rows of time and one value per column's variable. */
typedef struct {
    const Variable *vars[MAX_ITEMS];
    size_t ncols, nrows;
    double *rows; /* nrows x (1 + ncols) */
} Table;

typedef struct {
    const char *dir;
    Item sets[MAX_ITEMS], inputs[MAX_ITEMS], expects[MAX_ITEMS], prints[MAX_ITEMS];
    size_t nsets, ninputs, nexpects, nprints;
    double stop, step, tolerance;
    int expect_init_error, list;
    const char *in_path, *out_path;
    Table in;
} Options;

static int parse_number(const char *s, double *out) {
    char *end;
    errno = 0;
    *out = strtod(s, &end);
    return *s && !*end && errno != ERANGE && !isnan(*out);
}

/* NAME=VALUE (op "="), NAME>=VALUE or NAME<=VALUE (op ">" for either): the variable and the number. */
static int parse_item(const ModelDescription *md, const char *opt, const char *arg, const char *op, Item *item) {
    char name[256];
    const char *sep = strcmp(op, "=") == 0 ? strchr(arg, '=') : strstr(arg, ">=") ? strstr(arg, ">=") : strstr(arg, "<=");
    if (!op[0]) sep = arg + strlen(arg);
    if (!sep || sep == arg || (size_t)(sep - arg) >= sizeof name) {
        fprintf(stderr, "fmu_host: %s: malformed argument \"%s\"\n", opt, arg);
        return 0;
    }
    memcpy(name, arg, (size_t)(sep - arg));
    name[sep - arg] = 0;
    item->text = arg;
    item->var = md_find(md, name);
    if (!item->var || item->var->type == T_OTHER) {
        fprintf(stderr, "fmu_host: %s: unknown variable \"%s\" (not a Real, Integer or Boolean in "
                "modelDescription.xml)\n", opt, name);
        return 0;
    }
    if (!op[0]) return 1;
    item->ge = sep[0] == '>';
    const char *number = sep + (op[0] == '=' ? 1 : 2);
    if (!parse_number(number, &item->value) || (strcmp(opt, "--input") == 0 && !isfinite(item->value))) {
        fprintf(stderr, "fmu_host: %s %s: \"%s\" is not a valid number\n", opt, arg, number);
        return 0;
    }
    return 1;
}

static int parse_options(int argc, char **argv, const ModelDescription *md, Options *o) {
    o->stop = 1.0, o->step = 1e-3;
    for (int i = 2; i < argc; i++) {
        const char *a = argv[i], *arg = i + 1 < argc ? argv[i + 1] : NULL;
        int ok = 1;
        if (strcmp(a, "--expect-init-error") == 0) {
            o->expect_init_error = 1;
            continue;
        }
        if (strcmp(a, "--list") == 0) {
            o->list = 1;
            continue;
        }
        if (!arg) {
            fprintf(stderr, "fmu_host: unknown option or missing argument: %s\n", a);
            return 0;
        }
        i++;
        if (strcmp(a, "--stop") == 0) ok = parse_number(arg, &o->stop) && o->stop > 0;
        else if (strcmp(a, "--step") == 0) ok = parse_number(arg, &o->step) && o->step > 0;
        else if (strcmp(a, "--tolerance") == 0) ok = parse_number(arg, &o->tolerance) && o->tolerance > 0;
        else if (strcmp(a, "--in") == 0) o->in_path = arg;
        else if (strcmp(a, "--out") == 0) o->out_path = arg;
        else if (o->nsets >= MAX_ITEMS || o->ninputs >= MAX_ITEMS || o->nexpects >= MAX_ITEMS || o->nprints >= MAX_ITEMS) ok = 0;
        else if (strcmp(a, "--set") == 0) ok = parse_item(md, a, arg, "=", &o->sets[o->nsets++]);
        else if (strcmp(a, "--input") == 0) ok = parse_item(md, a, arg, "=", &o->inputs[o->ninputs++]);
        else if (strcmp(a, "--expect") == 0) ok = parse_item(md, a, arg, ">", &o->expects[o->nexpects++]);
        else if (strcmp(a, "--print") == 0) ok = parse_item(md, a, arg, "", &o->prints[o->nprints++]);
        else {
            fprintf(stderr, "fmu_host: unknown option %s\n", a);
            return 0;
        }
        if (!ok) {
            fprintf(stderr, "fmu_host: bad argument to %s: \"%s\"\n", a, arg);
            return 0;
        }
    }
    return 1;
}

/* ------------------------------------------------------------------------ */
/* Cross-check CSV files                                                    */

/* Read --in: a header of quoted or bare names ("time" first, then Real inputs), then rows of numbers with
 * non-decreasing time. Returns 0 with a message naming the file, line and column on any problem. */
static int read_table(const char *path, const ModelDescription *md, Table *t) {
    FILE *f = fopen(path, "r");
    if (!f) {
        fprintf(stderr, "fmu_host: --in %s: %s\n", path, strerror(errno));
        return 0;
    }
    char line[16384];
    int ok = 0;
    size_t cap = 0, lineno = 1;
    if (!fgets(line, sizeof line, f)) {
        fprintf(stderr, "fmu_host: --in %s: empty file\n", path);
        goto done;
    }
    size_t col = 0;
    for (char *tok = strtok(line, ",\r\n"); tok; tok = strtok(NULL, ",\r\n"), col++) {
        while (*tok == ' ' || *tok == '"') tok++;
        for (char *e = tok + strlen(tok); e > tok && (e[-1] == ' ' || e[-1] == '"');) *--e = 0;
        if (col == 0) continue; /* time */
        const Variable *v = NULL;
        for (size_t i = 0; i < md->nvars && !v; i++)
            if (strcmp(md->vars[i].name, tok) == 0) v = &md->vars[i];
        if (!v || v->type != T_REAL || strcmp(v->causality, "input") != 0 || t->ncols >= MAX_ITEMS) {
            fprintf(stderr, "fmu_host: --in %s: column %zu \"%s\" is not a Real input of the FMU\n", path, col + 1, tok);
            goto done;
        }
        t->vars[t->ncols++] = v;
    }
    while (fgets(line, sizeof line, f)) {
        lineno++;
        if (strspn(line, " \r\n") == strlen(line)) continue;
        if (t->nrows == cap) {
            cap = cap ? 2 * cap : 256;
            double *grown = realloc(t->rows, cap * (1 + t->ncols) * sizeof(double));
            if (!grown) goto done;
            t->rows = grown;
        }
        double *row = t->rows + t->nrows * (1 + t->ncols);
        char *p = line;
        for (size_t c = 0; c <= t->ncols; c++) {
            char *end;
            row[c] = strtod(p, &end);
            if (end == p || !isfinite(row[c]) || (c < t->ncols && *end != ',')) {
                fprintf(stderr, "fmu_host: --in %s: line %zu, column %zu: expected a finite number\n", path, lineno,
                        c + 1);
                goto done;
            }
            p = end + 1;
        }
        if (t->nrows > 0 && row[0] < row[-(long)(1 + t->ncols)]) {
            fprintf(stderr, "fmu_host: --in %s: line %zu: time %.17g is before the previous row's\n", path, lineno,
                    row[0]);
            goto done;
        }
        t->nrows++;
    }
    ok = t->nrows > 0;
    if (!ok) fprintf(stderr, "fmu_host: --in %s: no data rows\n", path);
done:
    fclose(f);
    return ok;
}

/* Column c of the table at time x: linear between rows, the last row of a repeated time, held beyond the ends. */
static double table_value(const Table *t, size_t c, double x) {
    const size_t w = 1 + t->ncols;
    size_t j = 0;
    while (j < t->nrows && t->rows[j * w] <= x) j++; /* first row after x */
    if (j == 0) return t->rows[1 + c];
    if (j == t->nrows) return t->rows[(j - 1) * w + 1 + c];
    const double *a = t->rows + (j - 1) * w, *b = t->rows + j * w;
    return a[1 + c] + (x - a[0]) / (b[0] - a[0]) * (b[1 + c] - a[1 + c]);
}

/* One row of --out: time and every Real output; the header first when t is the start. */
static int write_row(FILE *f, Fmu *fmu, const ModelDescription *md, double t, int header) {
    if (header) {
        fputs("\"time\"", f);
        for (size_t i = 0; i < md->nvars; i++)
            if (md->vars[i].type == T_REAL && strcmp(md->vars[i].causality, "output") == 0)
                fprintf(f, ",\"%s\"", md->vars[i].name);
        fputc('\n', f);
    }
    fprintf(f, "%.17g", t);
    for (size_t i = 0; i < md->nvars; i++) {
        const Variable *v = &md->vars[i];
        double value;
        if (v->type != T_REAL || strcmp(v->causality, "output") != 0) continue;
        if (get_value(fmu, v, &value) > fmi2Warning) return 0;
        fprintf(f, ",%.17g", value);
    }
    fputc('\n', f);
    return !ferror(f);
}

/* ------------------------------------------------------------------------ */

static int simulate(Fmu *fmu, const ModelDescription *md, const Options *o) {
    unsigned long before = fmu->messages;
    const char *failed = "a setter";
    int s = fmi2OK;
    for (size_t i = 0; i < o->nsets && s <= fmi2Warning; i++) s = set_value(fmu, o->sets[i].var, o->sets[i].value);
    for (size_t c = 0; c < o->in.ncols && s <= fmi2Warning; c++)
        s = set_value(fmu, o->in.vars[c], table_value(&o->in, c, 0.0));
    if (s <= fmi2Warning) s = initialize(fmu, o->stop, o->tolerance, &failed);
    if (o->expect_init_error) {
        if (s <= fmi2Warning) {
            fprintf(stderr, "fmu_host: expected the parameters to be refused, but initialization succeeded\n");
            finish(fmu, 1);
            return EXIT_FAIL;
        }
        const int logged = fmu->messages > before;
        fprintf(stderr, "fmu_host: %s returned %s as expected%s\n", failed, status_name(s),
                logged ? "" : ", but the FMU logged no message");
        finish(fmu, 0);
        return s >= fmi2Error && logged ? EXIT_OK : EXIT_FAIL;
    }
    if (s > fmi2Warning) {
        fprintf(stderr, "fmu_host: %s returned %s\n", failed, status_name(s));
        finish(fmu, 0);
        return EXIT_FAIL;
    }
    /* communication points t_k = k h; the last one is exactly the stop time */
    const double ratio = o->stop / o->step;
    if (ratio > 1e12) {
        fprintf(stderr, "fmu_host: --stop/--step gives too many steps (%.3g)\n", ratio);
        finish(fmu, 1);
        return EXIT_USAGE;
    }
    long long n = (long long)(ratio + 0.5);
    if (fabs((double)n - ratio) > 1e-9 * (n > 1 ? (double)n : 1.0)) n = (long long)ceil(ratio);
    FILE *out = NULL;
    if (o->out_path && !(out = fopen(o->out_path, "w"))) {
        fprintf(stderr, "fmu_host: --out %s: %s\n", o->out_path, strerror(errno));
        finish(fmu, 1);
        return EXIT_USAGE;
    }
    if (out && !write_row(out, fmu, md, 0.0, 1)) {
        fprintf(stderr, "fmu_host: --out %s: cannot read the outputs or write at t = 0\n", o->out_path);
        fclose(out);
        finish(fmu, 1);
        return EXIT_FAIL;
    }
    for (long long k = 0; k < n; k++) {
        const double t = (double)k * o->step, t_next = k + 1 == n ? o->stop : (double)(k + 1) * o->step;
        for (size_t i = 0; i < o->ninputs && s <= fmi2Warning; i++)
            s = set_value(fmu, o->inputs[i].var, o->inputs[i].value);
        for (size_t c = 0; c < o->in.ncols && s <= fmi2Warning; c++)
            s = set_value(fmu, o->in.vars[c], table_value(&o->in, c, t));
        if (s <= fmi2Warning) s = do_step(fmu, t, t_next - t);
        if (s <= fmi2Warning && out && !write_row(out, fmu, md, t_next, 0)) {
            fprintf(stderr, "fmu_host: --out %s: cannot read the outputs or write at t = %.17g\n", o->out_path, t_next);
            s = fmi2Error;
        }
        if (s > fmi2Warning) {
            if (out) fclose(out);
            fprintf(stderr, "fmu_host: doStep failed at t = %.17g (h = %.17g): %s\n", t, t_next - t, status_name(s));
            finish(fmu, 0);
            return EXIT_FAIL;
        }
    }
    if (out && fclose(out) != 0) {
        fprintf(stderr, "fmu_host: --out %s: %s\n", o->out_path, strerror(errno));
        finish(fmu, 1);
        return EXIT_FAIL;
    }
    int rc = EXIT_OK;
    for (size_t i = 0; i < o->nprints; i++) {
        double value;
        const Variable *v = o->prints[i].var;
        s = get_value(fmu, v, &value);
        if (s > fmi2Warning) rc = EXIT_FAIL;
        if (v->type == T_REAL) printf("%s = %.17g\n", v->name, value);
        else printf("%s = %.0f\n", v->name, value);
    }
    for (size_t i = 0; i < o->nexpects; i++) {
        const Item *e = &o->expects[i];
        double value;
        s = get_value(fmu, e->var, &value);
        if (s > fmi2Warning || !(e->ge ? value >= e->value : value <= e->value)) {
            fprintf(stderr, "CHECK FAILED: %s = %.17g (%s), expected %s\n", e->var->name, value, status_name(s),
                    e->text);
            rc = EXIT_FAIL;
        }
    }
    /* a non-finite Real output is a failure even if nobody asked for it */
    for (size_t i = 0; i < md->nvars; i++) {
        const Variable *v = &md->vars[i];
        double value;
        if (v->type != T_REAL || strcmp(v->causality, "output") != 0) continue;
        if (get_value(fmu, v, &value) > fmi2Warning || !isfinite(value)) {
            fprintf(stderr, "fmu_host: output %s = %.17g is not finite or not readable\n", v->name, value);
            rc = EXIT_FAIL;
        }
    }
    fflush(stdout);
    finish(fmu, 1);
    return rc;
}

int main(int argc, char **argv) {
    if (argc < 2 || strcmp(argv[1], "--help") == 0) {
        fputs(usage_text, argc < 2 ? stderr : stdout);
        return argc < 2 ? EXIT_USAGE : EXIT_OK;
    }
    char *dir = realpath(argv[1], NULL), path[PATH_MAX + 64], resources[PATH_MAX + 64];
    if (!dir) {
        fprintf(stderr, "fmu_host: cannot resolve directory \"%s\": %s\n", argv[1], strerror(errno));
        return EXIT_USAGE;
    }
    ModelDescription md = {0};
    Options *o = xalloc(sizeof *o);
    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    int rc = EXIT_USAGE;
    if (!md_read(path, &md) || !parse_options(argc, argv, &md, o)) goto out;
    if (o->in_path && !read_table(o->in_path, &md, &o->in)) goto out;
    if (o->list) {
        printf("fmiVersion = %d.0\nmodelIdentifier = %s\nguid = %s\n", md.version, md.identifier, md.guid);
        for (size_t i = 0; i < md.nvars; i++)
            printf("%u\t%d\t%s\t%s\n", md.vars[i].vr, (int)md.vars[i].type, md.vars[i].causality, md.vars[i].name);
        rc = EXIT_OK;
        goto out;
    }
    if (strchr(md.identifier, '/') || md.identifier[0] == '.') {
        fprintf(stderr, "fmu_host: invalid modelIdentifier \"%s\"\n", md.identifier);
        goto out;
    }
    snprintf(path, sizeof path, "%s/binaries/%s/%s.so", dir, md.version == 2 ? "linux64" : "x86_64-linux",
             md.identifier);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "fmu_host: cannot load %s: %s\n", path, dlerror());
        goto out;
    }
    Fmu fmu = {.version = md.version};
    snprintf(resources, sizeof resources, md.version == 2 ? "file://%s/resources" : "%s/resources/", dir);
    if (!load(lib, path, &fmu)) {
        dlclose(lib);
        goto out;
    }
    if (!instantiate(&fmu, &md, resources)) {
        fprintf(stderr, "fmu_host: instantiating \"%s\" (token %s) returned NULL\n", md.identifier, md.guid);
        rc = EXIT_FAIL;
    } else {
        rc = simulate(&fmu, &md, o);
    }
    dlclose(lib);
out:
    free(md.vars);
    free(o->in.rows);
    free(o);
    free(dir);
    return rc;
}
