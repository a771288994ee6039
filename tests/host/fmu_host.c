/* fmu_host: a minimal FMI 2.0 co-simulation importer written in C.
 *
 * It is the second, non-Python importer of the test suite: it loads an
 * extracted FMU with dlopen, drives it through the FMI 2.0 co-simulation
 * calling sequence and checks results, so that the FMUs are shown to work
 * without fmpy or any Python in the process.
 *
 * Build (from the repository root):
 *   gcc -std=c99 -Wall -Wextra -Werror -O2 -I fmus/fmi tests/host/fmu_host.c -o fmu_host -ldl
 *
 * Usage:
 *   fmu_host EXTRACTED_DIR [options]
 *     --set NAME=VALUE      set a Real/Integer/Boolean variable after instantiation,
 *                           before fmi2EnterInitializationMode (repeatable)
 *     --input NAME=VALUE    set a Real input before every doStep (repeatable)
 *     --stop T              stop time in s (default 1.0)
 *     --step H              communication step size in s (default 1e-3)
 *     --expect NAME>=VALUE  check the final value (repeatable)
 *     --expect NAME<=VALUE
 *     --expect-init-error   expect fmi2EnterInitializationMode or
 *                           fmi2ExitInitializationMode to return fmi2Error or
 *                           worse together with a log message
 *     --print NAME          print "NAME = value" at the end (repeatable)
 *     --list                print the variables found in modelDescription.xml and exit
 *
 * Exit status: 0 ok, 1 check failed or FMU error, 2 usage or load error.
 */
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

#define EXIT_OK 0
#define EXIT_FAIL 1
#define EXIT_USAGE 2

/* ------------------------------------------------------------------------ */
/* FMI function table, built from the X-macro of fmi2.h                      */

#define FMI2_PTR(ret, name, args) ret(*name) args;
typedef struct {
    FMI2_FUNCTIONS(FMI2_PTR)
} Fmi2Api;
#undef FMI2_PTR

/* Object pointers and function pointers have the same representation on
 * POSIX systems (required for dlsym to be usable at all). */
typedef char assert_fnptr_size[(sizeof(void *) == sizeof(void (*)(void))) ? 1 : -1];

/* ------------------------------------------------------------------------ */
/* Small helpers                                                            */

static void *xmalloc(size_t n)
{
    void *p = malloc(n ? n : 1);
    if (!p) {
        fprintf(stderr, "fmu_host: out of memory\n");
        exit(EXIT_USAGE);
    }
    return p;
}

static void *xrealloc(void *p, size_t n)
{
    void *q = realloc(p, n ? n : 1);
    if (!q) {
        fprintf(stderr, "fmu_host: out of memory\n");
        exit(EXIT_USAGE);
    }
    return q;
}

static char *xstrndup(const char *s, size_t n)
{
    char *d = xmalloc(n + 1);
    memcpy(d, s, n);
    d[n] = '\0';
    return d;
}

static char *xstrdup(const char *s)
{
    return xstrndup(s, strlen(s));
}

static char *concat3(const char *a, const char *b, const char *c)
{
    size_t la = strlen(a), lb = strlen(b), lc = strlen(c);
    char *d = xmalloc(la + lb + lc + 1);
    memcpy(d, a, la);
    memcpy(d + la, b, lb);
    memcpy(d + la + lb, c, lc);
    d[la + lb + lc] = '\0';
    return d;
}

/* Strict number parsing: the whole string must be consumed. */
static int parse_double(const char *s, double *out)
{
    char *end;
    double v;
    if (!s || !*s)
        return 0;
    errno = 0;
    v = strtod(s, &end);
    if (*end != '\0' || errno == ERANGE)
        return 0;
    *out = v;
    return 1;
}

static int parse_int(const char *s, int *out)
{
    char *end;
    long v;
    if (!s || !*s)
        return 0;
    errno = 0;
    v = strtol(s, &end, 10);
    if (*end != '\0' || errno == ERANGE || v < INT_MIN || v > INT_MAX)
        return 0;
    *out = (int)v;
    return 1;
}

static int parse_bool(const char *s, int *out)
{
    if (strcmp(s, "true") == 0 || strcmp(s, "1") == 0) {
        *out = fmi2True;
        return 1;
    }
    if (strcmp(s, "false") == 0 || strcmp(s, "0") == 0) {
        *out = fmi2False;
        return 1;
    }
    return 0;
}

static const char *status_name(fmi2Status s)
{
    switch (s) {
    case fmi2OK: return "fmi2OK";
    case fmi2Warning: return "fmi2Warning";
    case fmi2Discard: return "fmi2Discard";
    case fmi2Error: return "fmi2Error";
    case fmi2Fatal: return "fmi2Fatal";
    case fmi2Pending: return "fmi2Pending";
    }
    return "fmi2Status(?)";
}

/* ------------------------------------------------------------------------ */
/* modelDescription.xml: a minimal, careful parser                           */

typedef enum { VT_REAL, VT_INTEGER, VT_BOOLEAN, VT_ENUMERATION, VT_STRING, VT_UNKNOWN } VarType;

static const char *type_name(VarType t)
{
    switch (t) {
    case VT_REAL: return "Real";
    case VT_INTEGER: return "Integer";
    case VT_BOOLEAN: return "Boolean";
    case VT_ENUMERATION: return "Enumeration";
    case VT_STRING: return "String";
    case VT_UNKNOWN: break;
    }
    return "(no type element)";
}

typedef struct {
    char *name;
    char *causality; /* may be NULL (default "local") */
    fmi2ValueReference vr;
    VarType type;
} Variable;

typedef struct {
    char *fmi_version;
    char *guid;
    char *model_identifier; /* of the CoSimulation element */
    Variable *vars;
    size_t nvars;
} ModelDescription;

typedef struct {
    char *name;
    char *value; /* entity-decoded */
} Attr;

typedef struct {
    char *name;
    Attr *attrs;
    size_t nattrs;
    int self_closing;
} Tag;

static void tag_free(Tag *t)
{
    size_t i;
    for (i = 0; i < t->nattrs; i++) {
        free(t->attrs[i].name);
        free(t->attrs[i].value);
    }
    free(t->attrs);
    free(t->name);
    memset(t, 0, sizeof *t);
}

static const char *tag_attr(const Tag *t, const char *name)
{
    size_t i;
    for (i = 0; i < t->nattrs; i++)
        if (strcmp(t->attrs[i].name, name) == 0)
            return t->attrs[i].value;
    return NULL;
}

static int is_space(char c)
{
    return c == ' ' || c == '\t' || c == '\n' || c == '\r';
}

static int is_name_char(char c)
{
    /* Anything that cannot end a name: ASCII letters, digits, '_', ':', '-',
     * '.', and every non-ASCII byte (UTF-8 names). */
    unsigned char u = (unsigned char)c;
    return u >= 0x80 || (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
           c == '_' || c == ':' || c == '-' || c == '.';
}

/* Append the UTF-8 encoding of code point cp to buf. */
static size_t put_utf8(char *buf, unsigned long cp)
{
    if (cp < 0x80) {
        buf[0] = (char)cp;
        return 1;
    }
    if (cp < 0x800) {
        buf[0] = (char)(0xC0 | (cp >> 6));
        buf[1] = (char)(0x80 | (cp & 0x3F));
        return 2;
    }
    if (cp < 0x10000) {
        buf[0] = (char)(0xE0 | (cp >> 12));
        buf[1] = (char)(0x80 | ((cp >> 6) & 0x3F));
        buf[2] = (char)(0x80 | (cp & 0x3F));
        return 3;
    }
    buf[0] = (char)(0xF0 | (cp >> 18));
    buf[1] = (char)(0x80 | ((cp >> 12) & 0x3F));
    buf[2] = (char)(0x80 | ((cp >> 6) & 0x3F));
    buf[3] = (char)(0x80 | (cp & 0x3F));
    return 4;
}

/* Decode the XML entities of an attribute value [s, s+n). Returns NULL on a
 * malformed reference. The decoded text is never longer than the input. */
static char *decode_entities(const char *s, size_t n)
{
    char *out = xmalloc(n + 1);
    size_t i = 0, o = 0;
    while (i < n) {
        if (s[i] != '&') {
            out[o++] = s[i++];
            continue;
        }
        {
            size_t j = i + 1;
            while (j < n && s[j] != ';' && j - i < 12)
                j++;
            if (j >= n || s[j] != ';')
                goto bad;
            {
                const char *e = s + i + 1;
                size_t el = j - i - 1;
                if (el == 2 && strncmp(e, "lt", 2) == 0)
                    out[o++] = '<';
                else if (el == 2 && strncmp(e, "gt", 2) == 0)
                    out[o++] = '>';
                else if (el == 3 && strncmp(e, "amp", 3) == 0)
                    out[o++] = '&';
                else if (el == 4 && strncmp(e, "quot", 4) == 0)
                    out[o++] = '"';
                else if (el == 4 && strncmp(e, "apos", 4) == 0)
                    out[o++] = '\'';
                else if (el >= 2 && e[0] == '#') {
                    unsigned long cp = 0;
                    size_t k = 1;
                    int hex = (e[1] == 'x');
                    if (hex)
                        k = 2;
                    if (k >= el)
                        goto bad;
                    for (; k < el; k++) {
                        char c = e[k];
                        int d;
                        if (c >= '0' && c <= '9')
                            d = c - '0';
                        else if (hex && c >= 'a' && c <= 'f')
                            d = c - 'a' + 10;
                        else if (hex && c >= 'A' && c <= 'F')
                            d = c - 'A' + 10;
                        else
                            goto bad;
                        cp = cp * (hex ? 16u : 10u) + (unsigned long)d;
                        if (cp > 0x10FFFF)
                            goto bad;
                    }
                    if (cp == 0)
                        goto bad;
                    /* "&#N;" is at least 4 input bytes, UTF-8 at most 4. */
                    o += put_utf8(out + o, cp);
                } else
                    goto bad;
            }
            i = j + 1;
        }
    }
    out[o] = '\0';
    return out;
bad:
    free(out);
    return NULL;
}

/* Parse a start tag; *pp points just after '<'. On success *pp points just
 * after the closing '>'. Returns 0 with a message in err on a syntax error. */
static int parse_start_tag(const char **pp, Tag *tag, const char **err)
{
    const char *p = *pp, *start;
    memset(tag, 0, sizeof *tag);
    start = p;
    while (is_name_char(*p))
        p++;
    if (p == start) {
        *err = "expected an element name after '<'";
        return 0;
    }
    tag->name = xstrndup(start, (size_t)(p - start));
    for (;;) {
        const char *an, *av;
        size_t anl;
        char quote;
        int had_space = 0;
        while (is_space(*p)) {
            p++;
            had_space = 1;
        }
        if (*p == '>') {
            p++;
            break;
        }
        if (p[0] == '/' && p[1] == '>') {
            tag->self_closing = 1;
            p += 2;
            break;
        }
        if (*p == '\0') {
            *err = "unterminated start tag";
            goto fail;
        }
        if (!had_space) {
            *err = "expected whitespace between attributes";
            goto fail;
        }
        an = p;
        while (is_name_char(*p))
            p++;
        anl = (size_t)(p - an);
        if (anl == 0) {
            *err = "malformed attribute";
            goto fail;
        }
        while (is_space(*p))
            p++;
        if (*p != '=') {
            *err = "expected '=' after attribute name";
            goto fail;
        }
        p++;
        while (is_space(*p))
            p++;
        if (*p != '"' && *p != '\'') {
            *err = "expected a quoted attribute value";
            goto fail;
        }
        quote = *p++;
        av = p;
        while (*p && *p != quote) {
            if (*p == '<') {
                *err = "'<' inside an attribute value";
                goto fail;
            }
            p++;
        }
        if (*p != quote) {
            *err = "unterminated attribute value";
            goto fail;
        }
        {
            char *value = decode_entities(av, (size_t)(p - av));
            char *name;
            if (!value) {
                *err = "malformed entity reference in an attribute value";
                goto fail;
            }
            name = xstrndup(an, anl);
            if (tag_attr(tag, name)) {
                free(name);
                free(value);
                *err = "duplicate attribute";
                goto fail;
            }
            tag->attrs = xrealloc(tag->attrs, (tag->nattrs + 1) * sizeof *tag->attrs);
            tag->attrs[tag->nattrs].name = name;
            tag->attrs[tag->nattrs].value = value;
            tag->nattrs++;
        }
        p++; /* closing quote */
    }
    *pp = p;
    return 1;
fail:
    tag_free(tag);
    return 0;
}

static void md_free(ModelDescription *md)
{
    size_t i;
    for (i = 0; i < md->nvars; i++) {
        free(md->vars[i].name);
        free(md->vars[i].causality);
    }
    free(md->vars);
    free(md->fmi_version);
    free(md->guid);
    free(md->model_identifier);
    memset(md, 0, sizeof *md);
}

static char *read_file(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    char *buf = NULL;
    size_t cap = 0, n = 0;
    if (!f)
        return NULL;
    for (;;) {
        size_t r;
        if (cap - n < 4096) {
            cap = cap ? cap * 2 : 65536;
            buf = xrealloc(buf, cap + 1);
        }
        r = fread(buf + n, 1, cap - n, f);
        n += r;
        if (r == 0)
            break;
    }
    if (ferror(f)) {
        fclose(f);
        free(buf);
        return NULL;
    }
    fclose(f);
    buf[n] = '\0';
    *len = n;
    return buf;
}

/* Parse modelDescription.xml. Returns 1 on success; on failure prints a
 * message and returns 0. */
static int md_parse(const char *path, ModelDescription *md)
{
    size_t len = 0;
    char *text = read_file(path, &len);
    const char *p, *err = NULL;
    int depth = 0;          /* number of open elements */
    int root_seen = 0;
    int in_var = 0;         /* inside a ScalarVariable */
    int var_depth = 0;      /* depth of that ScalarVariable element */
    int model_vars_depth = 0; /* depth of ModelVariables, 0 if not inside */
    char **stack = NULL;    /* names of the open elements */
    size_t stack_cap = 0;
    int ok = 0;

    memset(md, 0, sizeof *md);
    if (!text) {
        fprintf(stderr, "fmu_host: cannot read %s: %s\n", path, strerror(errno));
        return 0;
    }
    if (strlen(text) != len) {
        fprintf(stderr, "fmu_host: %s contains a NUL byte (UTF-16 is not supported)\n", path);
        goto done;
    }
    p = text;
    if ((unsigned char)p[0] == 0xEF && (unsigned char)p[1] == 0xBB && (unsigned char)p[2] == 0xBF)
        p += 3; /* UTF-8 byte order mark */

    while (*p) {
        const char *lt = strchr(p, '<');
        if (!lt)
            break; /* trailing character data */
        p = lt + 1;
        if (strncmp(p, "!--", 3) == 0) {
            const char *e = strstr(p + 3, "-->");
            if (!e) {
                err = "unterminated comment";
                goto syntax;
            }
            p = e + 3;
        } else if (strncmp(p, "![CDATA[", 8) == 0) {
            const char *e = strstr(p + 8, "]]>");
            if (!e) {
                err = "unterminated CDATA section";
                goto syntax;
            }
            p = e + 3;
        } else if (*p == '?') {
            const char *e = strstr(p + 1, "?>");
            if (!e) {
                err = "unterminated processing instruction";
                goto syntax;
            }
            p = e + 2;
        } else if (*p == '!') {
            /* <!DOCTYPE ...>, possibly with an internal subset [...] */
            int bracket = 0;
            p++;
            while (*p && !(*p == '>' && bracket == 0)) {
                if (*p == '[')
                    bracket++;
                else if (*p == ']' && bracket > 0)
                    bracket--;
                p++;
            }
            if (!*p) {
                err = "unterminated <! declaration";
                goto syntax;
            }
            p++;
        } else if (*p == '/') {
            /* end tag */
            const char *s = ++p;
            size_t nl;
            while (is_name_char(*p))
                p++;
            nl = (size_t)(p - s);
            if (nl == 0) {
                err = "malformed end tag";
                goto syntax;
            }
            if (depth == 0) {
                err = "end tag without start tag";
                goto syntax;
            }
            if (strlen(stack[depth - 1]) != nl || strncmp(stack[depth - 1], s, nl) != 0) {
                err = "end tag does not match the open element";
                goto syntax;
            }
            while (is_space(*p))
                p++;
            if (*p != '>') {
                err = "malformed end tag";
                goto syntax;
            }
            p++;
            free(stack[depth - 1]);
            stack[depth - 1] = NULL;
            if (in_var && depth == var_depth)
                in_var = 0;
            if (model_vars_depth && depth == model_vars_depth)
                model_vars_depth = 0;
            depth--;
        } else {
            Tag tag;
            int d;
            if (!parse_start_tag(&p, &tag, &err))
                goto syntax;
            d = depth + 1; /* depth of this element */
            if (d == 1) {
                if (root_seen) {
                    tag_free(&tag);
                    err = "more than one root element";
                    goto syntax;
                }
                root_seen = 1;
                if (strcmp(tag.name, "fmiModelDescription") != 0) {
                    fprintf(stderr, "fmu_host: %s: root element is <%s>, expected <fmiModelDescription>\n", path,
                            tag.name);
                    tag_free(&tag);
                    goto done;
                }
                if (tag_attr(&tag, "fmiVersion"))
                    md->fmi_version = xstrdup(tag_attr(&tag, "fmiVersion"));
                if (tag_attr(&tag, "guid"))
                    md->guid = xstrdup(tag_attr(&tag, "guid"));
            } else if (d == 2 && strcmp(tag.name, "CoSimulation") == 0) {
                const char *mi = tag_attr(&tag, "modelIdentifier");
                if (md->model_identifier) {
                    tag_free(&tag);
                    err = "more than one <CoSimulation> element";
                    goto syntax;
                }
                if (!mi) {
                    fprintf(stderr, "fmu_host: %s: <CoSimulation> has no modelIdentifier attribute\n", path);
                    tag_free(&tag);
                    goto done;
                }
                md->model_identifier = xstrdup(mi);
            } else if (d == 2 && strcmp(tag.name, "ModelVariables") == 0) {
                if (!tag.self_closing)
                    model_vars_depth = d;
            } else if (model_vars_depth && d == model_vars_depth + 1 && strcmp(tag.name, "ScalarVariable") == 0) {
                const char *name = tag_attr(&tag, "name");
                const char *vrs = tag_attr(&tag, "valueReference");
                const char *caus = tag_attr(&tag, "causality");
                unsigned long vr;
                char *end;
                size_t i;
                if (!name || !*name) {
                    fprintf(stderr, "fmu_host: %s: ScalarVariable #%zu has no name\n", path, md->nvars + 1);
                    tag_free(&tag);
                    goto done;
                }
                if (!vrs || !*vrs || vrs[0] < '0' || vrs[0] > '9') {
                    fprintf(stderr, "fmu_host: %s: ScalarVariable \"%s\" has no valid valueReference\n", path,
                            name);
                    tag_free(&tag);
                    goto done;
                }
                errno = 0;
                vr = strtoul(vrs, &end, 10);
                if (*end != '\0' || errno == ERANGE || vr > 0xFFFFFFFFul) {
                    fprintf(stderr, "fmu_host: %s: ScalarVariable \"%s\" has an invalid valueReference \"%s\"\n",
                            path, name, vrs);
                    tag_free(&tag);
                    goto done;
                }
                for (i = 0; i < md->nvars; i++) {
                    if (strcmp(md->vars[i].name, name) == 0) {
                        fprintf(stderr, "fmu_host: %s: duplicate ScalarVariable name \"%s\"\n", path, name);
                        tag_free(&tag);
                        goto done;
                    }
                }
                md->vars = xrealloc(md->vars, (md->nvars + 1) * sizeof *md->vars);
                md->vars[md->nvars].name = xstrdup(name);
                md->vars[md->nvars].causality = caus ? xstrdup(caus) : NULL;
                md->vars[md->nvars].vr = (fmi2ValueReference)vr;
                md->vars[md->nvars].type = VT_UNKNOWN;
                md->nvars++;
                if (!tag.self_closing) {
                    in_var = 1;
                    var_depth = d;
                }
            } else if (in_var && d == var_depth + 1) {
                /* direct child of a ScalarVariable: the type element, or
                 * Annotations (whose children are deeper and ignored) */
                Variable *v = &md->vars[md->nvars - 1];
                VarType t = VT_UNKNOWN;
                if (strcmp(tag.name, "Real") == 0)
                    t = VT_REAL;
                else if (strcmp(tag.name, "Integer") == 0)
                    t = VT_INTEGER;
                else if (strcmp(tag.name, "Boolean") == 0)
                    t = VT_BOOLEAN;
                else if (strcmp(tag.name, "Enumeration") == 0)
                    t = VT_ENUMERATION;
                else if (strcmp(tag.name, "String") == 0)
                    t = VT_STRING;
                if (t != VT_UNKNOWN) {
                    if (v->type != VT_UNKNOWN) {
                        fprintf(stderr, "fmu_host: %s: ScalarVariable \"%s\" has more than one type element\n",
                                path, v->name);
                        tag_free(&tag);
                        goto done;
                    }
                    v->type = t;
                }
            }
            if (!tag.self_closing) {
                if ((size_t)d > stack_cap) {
                    stack_cap = stack_cap ? 2 * stack_cap : 16;
                    stack = xrealloc(stack, stack_cap * sizeof *stack);
                }
                stack[d - 1] = tag.name; /* take ownership */
                tag.name = NULL;
                depth = d;
            }
            tag_free(&tag);
        }
    }
    if (!root_seen) {
        err = "no root element";
        goto syntax;
    }
    if (depth != 0) {
        err = "unclosed element at end of file";
        goto syntax;
    }
    if (!md->fmi_version || strncmp(md->fmi_version, "2.", 2) != 0) {
        fprintf(stderr, "fmu_host: %s: fmiVersion is \"%s\", this host supports FMI 2.0 only\n", path,
                md->fmi_version ? md->fmi_version : "(missing)");
        goto done;
    }
    if (!md->guid) {
        fprintf(stderr, "fmu_host: %s: <fmiModelDescription> has no guid attribute\n", path);
        goto done;
    }
    if (!md->model_identifier) {
        fprintf(stderr, "fmu_host: %s: no <CoSimulation> element: the FMU does not support co-simulation\n", path);
        goto done;
    }
    ok = 1;
    goto done;
syntax:
    {
        /* report the line number of the error position */
        const char *q;
        unsigned line = 1;
        for (q = text; q < p && *q; q++)
            if (*q == '\n')
                line++;
        fprintf(stderr, "fmu_host: %s:%u: XML syntax error: %s\n", path, line, err);
    }
done:
    while (depth > 0)
        free(stack[--depth]);
    free(stack);
    free(text);
    if (!ok)
        md_free(md);
    return ok;
}

static const Variable *md_find(const ModelDescription *md, const char *name)
{
    size_t i;
    for (i = 0; i < md->nvars; i++)
        if (strcmp(md->vars[i].name, name) == 0)
            return &md->vars[i];
    return NULL;
}

/* ------------------------------------------------------------------------ */
/* Logger                                                                   */

typedef struct {
    unsigned long messages; /* number of messages logged so far */
} HostEnv;

static void logger(fmi2ComponentEnvironment env, fmi2String instanceName, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    HostEnv *h = (HostEnv *)env;
    char small[512];
    char *buf = small;
    int n;
    va_list ap;
    (void)instanceName;
    if (h)
        h->messages++;
    if (!message)
        message = "";
    va_start(ap, message);
    n = vsnprintf(small, sizeof small, message, ap);
    va_end(ap);
    if (n < 0) {
        buf = NULL;
    } else if ((size_t)n >= sizeof small) {
        buf = malloc((size_t)n + 1);
        if (buf) {
            va_start(ap, message);
            vsnprintf(buf, (size_t)n + 1, message, ap);
            va_end(ap);
        }
    }
    fprintf(stderr, "[%s %s] %s\n", status_name(status), category ? category : "",
            buf ? buf : message /* unformatted if formatting failed */);
    if (buf && buf != small)
        free(buf);
}

/* ------------------------------------------------------------------------ */
/* Options                                                                  */

typedef struct {
    const char *name; /* points into a copy owned by text */
    const char *value;
    char *text;
} NameValue;

typedef struct {
    char *name;
    int ge; /* 1: >=, 0: <= */
    double limit;
    const char *limit_text; /* as given */
    char *text;
} Expect;

typedef struct {
    const char *dir;
    NameValue *sets;
    size_t nsets;
    NameValue *inputs;
    size_t ninputs;
    Expect *expects;
    size_t nexpects;
    const char **prints;
    size_t nprints;
    double stop, step;
    int expect_init_error;
    int list;
} Options;

static void options_free(Options *o)
{
    size_t i;
    for (i = 0; i < o->nsets; i++)
        free(o->sets[i].text);
    for (i = 0; i < o->ninputs; i++)
        free(o->inputs[i].text);
    for (i = 0; i < o->nexpects; i++)
        free(o->expects[i].text);
    free(o->sets);
    free(o->inputs);
    free(o->expects);
    free(o->prints);
    memset(o, 0, sizeof *o);
}

static void usage(FILE *f)
{
    fprintf(f,
            "usage: fmu_host EXTRACTED_DIR [--set NAME=VALUE]... [--input NAME=VALUE]...\n"
            "                [--stop T] [--step H] [--expect NAME>=VALUE | --expect NAME<=VALUE]...\n"
            "                [--expect-init-error] [--print NAME]... [--list]\n"
            "  EXTRACTED_DIR  an unzipped FMI 2.0 FMU (modelDescription.xml, binaries/linux64/<id>.so)\n"
            "  --set NAME=VALUE      set a parameter before initialization (Real, Integer, Boolean)\n"
            "  --input NAME=VALUE    set a Real input before every step\n"
            "  --stop T              stop time [s] (default 1.0)\n"
            "  --step H              communication step size [s] (default 1e-3)\n"
            "  --expect NAME>=VALUE  check the final value (also NAME<=VALUE)\n"
            "  --expect-init-error   expect initialization to fail with fmi2Error or worse and a log message\n"
            "  --print NAME          print \"NAME = value\" at the end\n"
            "  --list                list the variables of modelDescription.xml and exit\n"
            "exit status: 0 ok, 1 check failed or FMU error, 2 usage or load error\n");
}

static int split_name_value(const char *opt, const char *arg, NameValue *nv)
{
    char *t = xstrdup(arg);
    char *eq = strchr(t, '=');
    if (!eq || eq == t) {
        fprintf(stderr, "fmu_host: %s expects NAME=VALUE, got \"%s\"\n", opt, arg);
        free(t);
        return 0;
    }
    *eq = '\0';
    nv->text = t;
    nv->name = t;
    nv->value = eq + 1;
    return 1;
}

static int parse_options(int argc, char **argv, Options *o)
{
    int i;
    memset(o, 0, sizeof *o);
    o->stop = 1.0;
    o->step = 1e-3;
    for (i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *arg = (i + 1 < argc) ? argv[i + 1] : NULL;
        int takes_arg = strcmp(a, "--set") == 0 || strcmp(a, "--input") == 0 || strcmp(a, "--stop") == 0 ||
                        strcmp(a, "--step") == 0 || strcmp(a, "--expect") == 0 || strcmp(a, "--print") == 0;
        if (takes_arg && !arg) {
            fprintf(stderr, "fmu_host: option %s needs an argument\n", a);
            return 0;
        }
        if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            usage(stdout);
            options_free(o);
            exit(EXIT_OK);
        } else if (strcmp(a, "--set") == 0 || strcmp(a, "--input") == 0) {
            NameValue nv;
            int is_set = (a[2] == 's');
            if (!split_name_value(a, arg, &nv))
                return 0;
            if (is_set) {
                o->sets = xrealloc(o->sets, (o->nsets + 1) * sizeof *o->sets);
                o->sets[o->nsets++] = nv;
            } else {
                o->inputs = xrealloc(o->inputs, (o->ninputs + 1) * sizeof *o->inputs);
                o->inputs[o->ninputs++] = nv;
            }
            i++;
        } else if (strcmp(a, "--stop") == 0 || strcmp(a, "--step") == 0) {
            double v;
            if (!parse_double(arg, &v) || !isfinite(v)) {
                fprintf(stderr, "fmu_host: %s expects a number, got \"%s\"\n", a, arg);
                return 0;
            }
            if (a[4] == 'o')
                o->stop = v;
            else
                o->step = v;
            i++;
        } else if (strcmp(a, "--expect") == 0) {
            Expect e;
            const char *ge = strstr(arg, ">=");
            const char *le = strstr(arg, "<=");
            const char *op = (ge && (!le || ge < le)) ? ge : le;
            memset(&e, 0, sizeof e);
            if (!op || op == arg) {
                fprintf(stderr, "fmu_host: --expect expects NAME>=VALUE or NAME<=VALUE, got \"%s\"\n", arg);
                return 0;
            }
            e.text = xstrdup(arg);
            e.name = e.text;
            e.text[op - arg] = '\0';
            e.ge = (op == ge);
            e.limit_text = e.text + (op - arg) + 2;
            if (!parse_double(e.limit_text, &e.limit) || isnan(e.limit)) {
                fprintf(stderr, "fmu_host: --expect %s: \"%s\" is not a number\n", arg, e.limit_text);
                free(e.text);
                return 0;
            }
            o->expects = xrealloc(o->expects, (o->nexpects + 1) * sizeof *o->expects);
            o->expects[o->nexpects++] = e;
            i++;
        } else if (strcmp(a, "--print") == 0) {
            o->prints = xrealloc(o->prints, (o->nprints + 1) * sizeof *o->prints);
            o->prints[o->nprints++] = arg;
            i++;
        } else if (strcmp(a, "--expect-init-error") == 0) {
            o->expect_init_error = 1;
        } else if (strcmp(a, "--list") == 0) {
            o->list = 1;
        } else if (a[0] == '-' && a[1] != '\0') {
            fprintf(stderr, "fmu_host: unknown option \"%s\"\n", a);
            return 0;
        } else if (!o->dir) {
            o->dir = a;
        } else {
            fprintf(stderr, "fmu_host: more than one EXTRACTED_DIR given (\"%s\", \"%s\")\n", o->dir, a);
            return 0;
        }
    }
    if (!o->dir) {
        fprintf(stderr, "fmu_host: missing EXTRACTED_DIR\n");
        return 0;
    }
    if (!(o->stop >= 0.0)) {
        fprintf(stderr, "fmu_host: --stop must be >= 0, got %.17g\n", o->stop);
        return 0;
    }
    if (!(o->step > 0.0)) {
        fprintf(stderr, "fmu_host: --step must be > 0, got %.17g\n", o->step);
        return 0;
    }
    return 1;
}

/* ------------------------------------------------------------------------ */
/* Loading                                                                  */

static int load_symbol(void *lib, const char *so_path, const char *name, void *dst)
{
    void *sym;
    dlerror();
    sym = dlsym(lib, name);
    if (!sym) {
        fprintf(stderr, "fmu_host: %s: missing symbol %s\n", so_path, name);
        return 0;
    }
    memcpy(dst, &sym, sizeof sym);
    return 1;
}

/* Resolve the functions this host calls. */
static int load_api(void *lib, const char *so_path, Fmi2Api *api)
{
#define LOAD(name)                                          \
    if (!load_symbol(lib, so_path, #name, (void *)&api->name)) \
        return 0;
    memset(api, 0, sizeof *api);
    LOAD(fmi2Instantiate)
    LOAD(fmi2FreeInstance)
    LOAD(fmi2SetupExperiment)
    LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationMode)
    LOAD(fmi2Terminate)
    LOAD(fmi2DoStep)
    LOAD(fmi2GetReal)
    LOAD(fmi2SetReal)
    LOAD(fmi2GetInteger)
    LOAD(fmi2SetInteger)
    LOAD(fmi2GetBoolean)
    LOAD(fmi2SetBoolean)
#undef LOAD
    return 1;
}

/* ------------------------------------------------------------------------ */
/* Simulation                                                               */

typedef struct {
    const Variable *var;
    const char *value;
    double real;
    int integer;
} PreparedSet;

/* Read a variable as a double; Real values must be finite. Returns 1 if ok;
 * *st receives the status of the fmi2Get call. */
static int get_value(const Fmi2Api *api, fmi2Component c, const Variable *v, double *out, fmi2Status *st)
{
    fmi2Status s;
    if (v->type == VT_REAL) {
        fmi2Real r = 0.0;
        *st = s = api->fmi2GetReal(c, &v->vr, 1, &r);
        if (s > fmi2Warning) {
            fprintf(stderr, "fmu_host: fmi2GetReal(%s) returned %s\n", v->name, status_name(s));
            return 0;
        }
        *out = r;
        if (!isfinite(r)) {
            fprintf(stderr, "fmu_host: %s = %.17g is not finite\n", v->name, r);
            return 0;
        }
    } else if (v->type == VT_INTEGER || v->type == VT_ENUMERATION) {
        fmi2Integer i = 0;
        *st = s = api->fmi2GetInteger(c, &v->vr, 1, &i);
        if (s > fmi2Warning) {
            fprintf(stderr, "fmu_host: fmi2GetInteger(%s) returned %s\n", v->name, status_name(s));
            return 0;
        }
        *out = (double)i;
    } else {
        fmi2Boolean b = fmi2False;
        *st = s = api->fmi2GetBoolean(c, &v->vr, 1, &b);
        if (s > fmi2Warning) {
            fprintf(stderr, "fmu_host: fmi2GetBoolean(%s) returned %s\n", v->name, status_name(s));
            return 0;
        }
        *out = b ? 1.0 : 0.0;
    }
    return 1;
}

static const Variable *lookup(const ModelDescription *md, const char *opt, const char *name, int real_only)
{
    const Variable *v = md_find(md, name);
    if (!v) {
        fprintf(stderr, "fmu_host: %s: unknown variable \"%s\" (not in modelDescription.xml)\n", opt, name);
        return NULL;
    }
    if (real_only && v->type != VT_REAL) {
        fprintf(stderr, "fmu_host: %s: variable \"%s\" is %s, expected Real\n", opt, name, type_name(v->type));
        return NULL;
    }
    if (v->type != VT_REAL && v->type != VT_INTEGER && v->type != VT_ENUMERATION && v->type != VT_BOOLEAN) {
        fprintf(stderr, "fmu_host: %s: variable \"%s\" has unsupported type %s\n", opt, name, type_name(v->type));
        return NULL;
    }
    return v;
}

int main(int argc, char **argv)
{
    Options opt;
    ModelDescription md;
    char *absdir = NULL, *md_path = NULL, *so_path = NULL, *resources = NULL, *so_rel = NULL;
    void *lib = NULL;
    Fmi2Api api;
    HostEnv env = {0};
    fmi2CallbackFunctions cb;
    fmi2Component comp = NULL;
    PreparedSet *sets = NULL;
    const Variable **inputs = NULL;
    double *input_values = NULL;
    const Variable **prints = NULL;
    const Variable **expects = NULL;
    int rc = EXIT_USAGE;
    int free_instance = 0; /* whether fmi2FreeInstance may be called */
    int terminate = 0;     /* whether fmi2Terminate should be called */
    size_t i;
    fmi2Status s;

    memset(&md, 0, sizeof md);
    memset(&api, 0, sizeof api);
    if (!parse_options(argc, argv, &opt)) {
        fprintf(stderr, "usage: fmu_host EXTRACTED_DIR [options]   (fmu_host --help for the options)\n");
        options_free(&opt);
        return EXIT_USAGE;
    }

    absdir = realpath(opt.dir, NULL);
    if (!absdir) {
        fprintf(stderr, "fmu_host: cannot resolve directory \"%s\": %s\n", opt.dir, strerror(errno));
        goto out;
    }
    md_path = concat3(absdir, "/", "modelDescription.xml");
    if (!md_parse(md_path, &md))
        goto out;

    if (opt.list) {
        printf("modelIdentifier = %s\nguid = %s\n", md.model_identifier, md.guid);
        for (i = 0; i < md.nvars; i++)
            printf("%u\t%s\t%s\t%s\n", md.vars[i].vr, type_name(md.vars[i].type),
                   md.vars[i].causality ? md.vars[i].causality : "local", md.vars[i].name);
        rc = EXIT_OK;
        goto out;
    }

    /* Resolve every name given on the command line before loading code. */
    sets = xmalloc(opt.nsets * sizeof *sets);
    for (i = 0; i < opt.nsets; i++) {
        const Variable *v = lookup(&md, "--set", opt.sets[i].name, 0);
        const char *val = opt.sets[i].value;
        int ok = 1;
        if (!v)
            goto out;
        sets[i].var = v;
        sets[i].value = val;
        if (v->type == VT_REAL)
            ok = parse_double(val, &sets[i].real) && !isnan(sets[i].real);
        else if (v->type == VT_BOOLEAN)
            ok = parse_bool(val, &sets[i].integer);
        else
            ok = parse_int(val, &sets[i].integer);
        if (!ok) {
            fprintf(stderr, "fmu_host: --set %s=%s: \"%s\" is not a valid %s value\n", v->name, val, val,
                    type_name(v->type));
            goto out;
        }
    }
    inputs = xmalloc(opt.ninputs * sizeof *inputs);
    input_values = xmalloc(opt.ninputs * sizeof *input_values);
    for (i = 0; i < opt.ninputs; i++) {
        inputs[i] = lookup(&md, "--input", opt.inputs[i].name, 1);
        if (!inputs[i])
            goto out;
        if (!parse_double(opt.inputs[i].value, &input_values[i]) || !isfinite(input_values[i])) {
            fprintf(stderr, "fmu_host: --input %s=%s: \"%s\" is not a finite number\n", opt.inputs[i].name,
                    opt.inputs[i].value, opt.inputs[i].value);
            goto out;
        }
    }
    prints = xmalloc(opt.nprints * sizeof *prints);
    for (i = 0; i < opt.nprints; i++) {
        prints[i] = lookup(&md, "--print", opt.prints[i], 0);
        if (!prints[i])
            goto out;
    }
    expects = xmalloc(opt.nexpects * sizeof *expects);
    for (i = 0; i < opt.nexpects; i++) {
        expects[i] = lookup(&md, "--expect", opt.expects[i].name, 0);
        if (!expects[i])
            goto out;
    }

    /* Load the binary. */
    {
        const char *id = md.model_identifier;
        if (!*id || strchr(id, '/') || strcmp(id, ".") == 0 || strcmp(id, "..") == 0) {
            fprintf(stderr, "fmu_host: invalid modelIdentifier \"%s\"\n", id);
            goto out;
        }
        so_rel = concat3("/binaries/linux64/", id, ".so");
        so_path = concat3(absdir, so_rel, "");
    }
    lib = dlopen(so_path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        const char *e = dlerror();
        fprintf(stderr, "fmu_host: cannot load %s: %s\n", so_path, e ? e : "unknown error");
        goto out;
    }
    if (!load_api(lib, so_path, &api))
        goto out;

    /* From here on, failures are FMU errors. */
    rc = EXIT_FAIL;
    resources = concat3("file://", absdir, "/resources");
    cb.logger = logger;
    cb.allocateMemory = calloc;
    cb.freeMemory = free;
    cb.stepFinished = NULL;
    cb.componentEnvironment = &env;
    comp = api.fmi2Instantiate(md.model_identifier, fmi2CoSimulation, md.guid, resources, &cb,
                               fmi2False /* visible */, fmi2True /* loggingOn */);
    if (!comp) {
        fprintf(stderr, "fmu_host: fmi2Instantiate(\"%s\", fmi2CoSimulation, guid \"%s\") returned NULL\n",
                md.model_identifier, md.guid);
        goto out;
    }
    free_instance = 1;

    for (i = 0; i < opt.nsets; i++) {
        const Variable *v = sets[i].var;
        const char *fn;
        if (v->type == VT_REAL) {
            fn = "fmi2SetReal";
            s = api.fmi2SetReal(comp, &v->vr, 1, &sets[i].real);
        } else if (v->type == VT_BOOLEAN) {
            fmi2Boolean b = sets[i].integer;
            fn = "fmi2SetBoolean";
            s = api.fmi2SetBoolean(comp, &v->vr, 1, &b);
        } else {
            fmi2Integer n = sets[i].integer;
            fn = "fmi2SetInteger";
            s = api.fmi2SetInteger(comp, &v->vr, 1, &n);
        }
        if (s > fmi2Warning) {
            fprintf(stderr, "fmu_host: %s(%s = %s) returned %s\n", fn, v->name, sets[i].value, status_name(s));
            if (s == fmi2Fatal)
                free_instance = 0;
            goto out;
        }
    }

    s = api.fmi2SetupExperiment(comp, fmi2False, 0.0, 0.0, fmi2True, opt.stop);
    if (s > fmi2Warning) {
        fprintf(stderr, "fmu_host: fmi2SetupExperiment returned %s\n", status_name(s));
        if (s == fmi2Fatal)
            free_instance = 0;
        goto out;
    }

    {
        unsigned long before = env.messages;
        const char *failed = "fmi2EnterInitializationMode";
        s = api.fmi2EnterInitializationMode(comp);
        if (s <= fmi2Warning) {
            failed = "fmi2ExitInitializationMode";
            s = api.fmi2ExitInitializationMode(comp);
        }
        if (opt.expect_init_error) {
            if (s >= fmi2Error) {
                if (s == fmi2Fatal)
                    free_instance = 0;
                if (env.messages > before) {
                    fprintf(stderr, "fmu_host: %s returned %s as expected\n", failed, status_name(s));
                    rc = EXIT_OK;
                } else {
                    fprintf(stderr, "fmu_host: %s returned %s as expected, but the FMU logged no message\n",
                            failed, status_name(s));
                }
            } else if (s == fmi2OK || s == fmi2Warning) {
                fprintf(stderr, "fmu_host: expected initialization to fail, but it succeeded\n");
                terminate = 1;
            } else {
                fprintf(stderr, "fmu_host: expected fmi2Error or worse from initialization, %s returned %s\n",
                        failed, status_name(s));
            }
            goto out;
        }
        if (s > fmi2Warning) {
            fprintf(stderr, "fmu_host: %s returned %s\n", failed, status_name(s));
            if (s == fmi2Fatal)
                free_instance = 0;
            goto out;
        }
    }
    terminate = 1;

    /* Communication points t_k = k*h; the last one is exactly the stop time. */
    {
        const double h = opt.step, stop = opt.stop;
        double ratio = stop / h;
        long long n, k;
        if (ratio > 1e12) {
            fprintf(stderr, "fmu_host: --stop/--step gives too many steps (%.3g)\n", ratio);
            rc = EXIT_USAGE;
            goto out;
        }
        /* (no floor/ceil: the host links without -lm) */
        n = (long long)(ratio + 0.5); /* nearest integer, ratio >= 0 */
        if (fabs((double)n - ratio) > 1e-9 * (n > 1 ? (double)n : 1.0)) {
            /* stop is not a multiple of h: one more, shorter last step */
            n = (long long)ratio;
            if ((double)n < ratio)
                n++;
        }
        for (k = 0; k < n; k++) {
            double t = (double)k * h;
            double t_next = (k + 1 == n) ? stop : (double)(k + 1) * h;
            if (opt.ninputs) {
                for (i = 0; i < opt.ninputs; i++) {
                    s = api.fmi2SetReal(comp, &inputs[i]->vr, 1, &input_values[i]);
                    if (s > fmi2Warning) {
                        fprintf(stderr, "fmu_host: fmi2SetReal(%s) returned %s at t = %.17g\n", inputs[i]->name,
                                status_name(s), t);
                        terminate = 0;
                        if (s == fmi2Fatal)
                            free_instance = 0;
                        goto out;
                    }
                }
            }
            s = api.fmi2DoStep(comp, t, t_next - t, fmi2True);
            if (s > fmi2Warning) {
                fprintf(stderr, "fmu_host: doStep failed at t = %.17g (h = %.17g): %s\n", t, t_next - t,
                        status_name(s));
                /* After fmi2Discard the FMU may be terminated; after fmi2Error
                 * only freed; after fmi2Fatal nothing may be called. */
                terminate = (s == fmi2Discard);
                if (s == fmi2Fatal)
                    free_instance = 0;
                goto out;
            }
        }
    }

    /* Results. */
    {
        int failed = 0;
        fmi2Status gs = fmi2OK;
        for (i = 0; i < opt.nprints; i++) {
            const Variable *v = prints[i];
            double val = 0.0;
            if (!get_value(&api, comp, v, &val, &gs)) {
                failed = 1;
                if (gs > fmi2Warning)
                    goto get_failed;
                /* a non-finite Real is still printed, then fails the run */
            }
            if (v->type == VT_REAL)
                printf("%s = %.17g\n", v->name, val);
            else
                printf("%s = %d\n", v->name, (int)val);
        }
        for (i = 0; i < opt.nexpects; i++) {
            const Expect *e = &opt.expects[i];
            double val;
            int pass;
            if (!get_value(&api, comp, expects[i], &val, &gs)) {
                failed = 1;
                if (gs > fmi2Warning)
                    goto get_failed;
                continue;
            }
            pass = e->ge ? (val >= e->limit) : (val <= e->limit);
            if (!pass) {
                fprintf(stderr, "CHECK FAILED: %s = %.17g, expected %s %s\n", e->name, val, e->ge ? ">=" : "<=",
                        e->limit_text);
                failed = 1;
            }
        }
        /* A non-finite Real output is a failure even if nobody asked for it. */
        for (i = 0; i < md.nvars; i++) {
            const Variable *v = &md.vars[i];
            double val;
            size_t j;
            int seen = 0;
            if (v->type != VT_REAL || !v->causality || strcmp(v->causality, "output") != 0)
                continue;
            for (j = 0; j < opt.nprints; j++)
                seen |= (prints[j] == v);
            for (j = 0; j < opt.nexpects; j++)
                seen |= (expects[j] == v);
            if (!seen)
                if (!get_value(&api, comp, v, &val, &gs)) {
                    failed = 1;
                    if (gs > fmi2Warning)
                        goto get_failed;
                }
        }
    get_failed:
        if (gs > fmi2Warning) {
            terminate = (gs == fmi2Discard);
            if (gs == fmi2Fatal)
                free_instance = 0;
        }
        fflush(stdout);
        rc = failed ? EXIT_FAIL : EXIT_OK;
    }

out:
    if (comp) {
        if (terminate) {
            s = api.fmi2Terminate(comp);
            if (s > fmi2Warning) {
                fprintf(stderr, "fmu_host: fmi2Terminate returned %s\n", status_name(s));
                if (rc == EXIT_OK)
                    rc = EXIT_FAIL;
                if (s == fmi2Fatal)
                    free_instance = 0;
            }
        }
        if (free_instance)
            api.fmi2FreeInstance(comp);
    }
    if (lib)
        dlclose(lib);
    free(sets);
    free(inputs);
    free(input_values);
    free(prints);
    free(expects);
    free(resources);
    free(so_path);
    free(so_rel);
    free(md_path);
    free(absdir);
    md_free(&md);
    options_free(&opt);
    return rc;
}
