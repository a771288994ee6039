/* Writes modelDescription.xml for the model whose config.h is on the include path, from the same declaration the
 * FMU binary is compiled from (declarations.h). One generator, two back-ends:
 *   modeldescription 2 > fmi2/modelDescription.xml      modeldescription 3 > fmi3/modelDescription.xml
 * It stops the build (exit 1, a message on stderr) when the declaration is inconsistent: a unit missing from the
 * unit table, a structural parameter that is not a bounded Integer parameter, state blocks that do not add up to
 * MODEL_STATES at the structural parameters' maxima. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "declarations.h"

#define STRINGIFY_(x) #x
#define STRINGIFY(x) STRINGIFY_(x)
#define IDENTIFIER STRINGIFY(MODEL_IDENTIFIER)
#define TOOL "pneumatic-lines"

typedef struct {
    const char *name;
    int kg, m, s, K; /* SI base-unit exponents */
} Unit;

/* every unit a declaration may use */
static const Unit units[] = {
    {"Pa", 1, -1, -2, 0},     {"m", 0, 1, 0, 0},         {"m2", 0, 2, 0, 0},       {"m3", 0, 3, 0, 0},
    {"m3/s", 0, 3, -1, 0},    {"s", 0, 0, 1, 0},         {"m/s", 0, 1, -1, 0},     {"kg", 1, 0, 0, 0},
    {"kg/s", 1, 0, -1, 0},    {"K", 0, 0, 0, 1},         {"K/s", 0, 0, -1, 1},     {"N", 1, 1, -2, 0},
    {"N/m", 1, 0, -2, 0},     {"N.s/m", 1, 0, -1, 0},    {"Pa.s", 1, -1, -1, 0},   {"W/K", 1, 2, -3, -1},
    {"Hz", 0, 0, -1, 0},      {"m3/(s.Pa)", -1, 4, 1, 0}, {"Pa/s", 1, -1, -3, 0},  {"kg/s2", 1, 0, -2, 0},
    {"m/s2", 0, 1, -2, 0},    {"J", 1, 2, -2, 0},        {"W", 1, 2, -3, 0},
};
#define N_UNITS (sizeof units / sizeof units[0])
static const char *const causality_names[] = {"parameter", "input", "output", "local"};

static int has_unit(const Declaration *d) { return d->unit[0] && strcmp(d->unit, "1") != 0; }

static void xml_text(const char *s) {
    for (; *s; s++) {
        switch (*s) {
        case '&': fputs("&amp;", stdout); break;
        case '<': fputs("&lt;", stdout); break;
        case '>': fputs("&gt;", stdout); break;
        case '"': fputs("&quot;", stdout); break;
        default: putchar(*s);
        }
    }
}

static void number(const char *attribute, double value, int integer) {
    if (integer) printf(" %s=\"%d\"", attribute, (int)value);
    else printf(" %s=\"%.17g\"", attribute, value);
}

/* --- checks shared by both back-ends --- */

static int check_declaration(int used[N_UNITS]) {
    for (size_t i = 0; i < N_DECLARATIONS; i++) {
        const Declaration *d = &declarations[i];
        if (has_unit(d)) {
            size_t u = 0;
            while (u < N_UNITS && strcmp(units[u].name, d->unit) != 0) u++;
            if (u == N_UNITS) {
                fprintf(stderr, "modeldescription: unit \"%s\" of %s is not in the unit table\n", d->unit, d->name);
                return 1;
            }
            used[u] = 1;
        }
        if (declaration_is_structural(d) &&
            !(d->type == TYPE_INTEGER && d->causality == CAUSALITY_parameter && d->dim == 1 && d->min < d->max)) {
            fprintf(stderr, "modeldescription: structural parameter %s must be a bounded scalar INTEGER parameter\n",
                    d->name);
            return 1;
        }
    }
    /* the FMI 2 count is the state blocks' at the structural parameters' maxima */
    Variables v;
    memset(&v, 0, sizeof v);
    for (size_t i = 0; i < N_DECLARATIONS; i++)
        if (declaration_is_structural(&declarations[i])) {
            const int max = (int)declarations[i].max;
            memcpy((char *)&v + declarations[i].offset, &max, sizeof max);
        }
    for (int b = 0; b < MODEL_STATE_BLOCK_COUNT; b++) {
        if (state_blocks[b].size_offset == (size_t)-1) continue;
        int structural = 0;
        for (const size_t *o = structural_offsets; *o != (size_t)-1; o++) structural |= *o == state_blocks[b].size_offset;
        if (!structural) {
            fprintf(stderr, "modeldescription: state block %s is sized by %s, which is not in "
                    "MODEL_STRUCTURAL_PARAMETERS\n", state_blocks[b].name, state_blocks[b].size_parameter);
            return 1;
        }
    }
    if (declared_states(&v) != (size_t)MODEL_STATES) {
        fprintf(stderr, "modeldescription: the state blocks hold %zu states at the structural parameters' maxima, "
                "MODEL_STATES is %d\n", declared_states(&v), MODEL_STATES);
        return 1;
    }
    return 0;
}

static void unit_definitions(const int used[N_UNITS]) {
    int any = 0;
    for (size_t i = 0; i < N_UNITS; i++) any |= used[i];
    if (any) printf("  <UnitDefinitions>\n");
    for (size_t i = 0; i < N_UNITS; i++) {
        if (!used[i]) continue;
        printf("    <Unit name=\"%s\"><BaseUnit", units[i].name);
        if (units[i].kg) printf(" kg=\"%d\"", units[i].kg);
        if (units[i].m) printf(" m=\"%d\"", units[i].m);
        if (units[i].s) printf(" s=\"%d\"", units[i].s);
        if (units[i].K) printf(" K=\"%d\"", units[i].K);
        printf("/></Unit>\n");
    }
    if (any) printf("  </UnitDefinitions>\n");
    printf("  <DefaultExperiment startTime=\"0\" stopTime=\"1\" stepSize=\"0.001\"/>\n");
}

static void header(const char *version, const char *token_attribute) {
    char guid[64];
    model_guid(guid, sizeof guid);
    printf("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    printf("<fmiModelDescription fmiVersion=\"%s\" modelName=\"%s\" %s=\"%s\"\n  description=\"", version, IDENTIFIER,
           token_attribute, guid);
    xml_text(MODEL_DESCRIPTION);
    printf("\"\n  generationTool=\"" TOOL " fmus/fmi/modeldescription.c\" variableNamingConvention=\"structured\"");
}

/* Attributes every variable element of a declared element has (name, reference, causality, ...). */
static void variable_attributes(const Declaration *d, int j, int vr, const char *causality) {
    printf(" name=\"%s", d->name);
    if (d->dim > 1) printf("[%d]", j + 1);
    printf("\" valueReference=\"%d\" causality=\"%s\" variability=\"%s\"", vr, causality, d->variability);
    if (d->causality == CAUSALITY_output || d->causality == CAUSALITY_local) printf(" initial=\"calculated\"");
    printf(" description=\"");
    xml_text(d->description);
    printf("\"");
}

/* start/min/max (and unit) attributes of a Real or Integer element. */
static void value_attributes(const Declaration *d, int j, int integer) {
    const int settable = d->causality == CAUSALITY_parameter || d->causality == CAUSALITY_input;
    if (!integer && has_unit(d)) printf(" unit=\"%s\"", d->unit);
    if (settable) number("start", d->start_array ? d->start_array[j] : d->start, integer);
    if (d->causality == CAUSALITY_parameter && d->min < d->max) { /* inputs are not range-checked: no min/max */
        if (isfinite(d->min)) number("min", d->min, integer);
        if (isfinite(d->max)) number("max", d->max, integer);
    }
}

/* --- FMI 2.0 --- */

static void fmi2(const int used[N_UNITS]) {
    header("2.0", "guid");
    printf(" numberOfEventIndicators=\"0\">\n");
#ifndef MODEL_HAS_DO_STEP
    printf("  <ModelExchange modelIdentifier=\"%s\" canGetAndSetFMUstate=\"true\" canSerializeFMUstate=\"true\""
           " canNotUseMemoryManagementFunctions=\"true\"/>\n", IDENTIFIER);
    const char *state_flags = " canGetAndSetFMUstate=\"true\" canSerializeFMUstate=\"true\"";
#else
    const char *state_flags = "";
#endif
    printf("  <CoSimulation modelIdentifier=\"%s\" canHandleVariableCommunicationStepSize=\"true\"%s"
           " canNotUseMemoryManagementFunctions=\"true\"/>\n", IDENTIFIER, state_flags);
    unit_definitions(used);
#ifdef MODEL_CONTRACT
    printf("  <VendorAnnotations><Tool name=\"" TOOL "\"><Contract name=\"%s\"/></Tool></VendorAnnotations>\n",
           MODEL_CONTRACT);
#endif
    printf("  <ModelVariables>\n");
    int index = 0;
    for (size_t i = 0; i < N_DECLARATIONS; i++) {
        const Declaration *d = &declarations[i];
        for (int j = 0; j < d->dim; j++, index++) {
            printf("    <ScalarVariable");
            variable_attributes(d, j, index, causality_names[d->causality]);
            if (d->type == TYPE_STRING) {
                printf(">\n      <String start=\"");
                xml_text(d->start_string);
                printf("\"/>\n    </ScalarVariable>\n");
                continue;
            }
            printf(">\n      <%s", d->type == TYPE_INTEGER ? "Integer" : "Real");
            value_attributes(d, j, d->type == TYPE_INTEGER);
            printf("/>\n    </ScalarVariable>\n");
        }
    }
    const int first_state = index + 1;
    if (MODEL_STATES > 0)
        printf("    <!-- FMI 2.0 cannot size the state vector by a parameter: this FMU declares its most states (%d)"
               " and the model uses the first nx of them; unused states stay 0. The FMI 3.0 FMU declares exactly the"
               " states in use. -->\n", MODEL_STATES);
    for (int i = 0; i < MODEL_STATES; i++)
        printf("    <ScalarVariable name=\"x[%d]\" valueReference=\"%d\" causality=\"local\" variability=\"continuous\""
               " initial=\"calculated\" description=\"continuous state %d (unused states stay 0)\">\n      <Real/>\n"
               "    </ScalarVariable>\n", i + 1, vr_states_begin + i, i + 1);
    for (int i = 0; i < MODEL_STATES; i++)
        printf("    <ScalarVariable name=\"der(x[%d])\" valueReference=\"%d\" causality=\"local\" variability=\"continuous\""
               " initial=\"calculated\">\n      <Real derivative=\"%d\"/>\n    </ScalarVariable>\n",
               i + 1, vr_states_begin + MODEL_STATES + i, first_state + i);
    printf("  </ModelVariables>\n  <ModelStructure>\n");
    for (int pass = 0; pass < 2; pass++) { /* Outputs, then (after the derivatives) InitialUnknowns */
        printf(pass == 0 ? "    <Outputs>\n" : "    <InitialUnknowns>\n");
        index = 0;
        for (size_t i = 0; i < N_DECLARATIONS; i++)
            for (int j = 0; j < declarations[i].dim; j++, index++)
                if (declarations[i].causality == CAUSALITY_output) printf("      <Unknown index=\"%d\"/>\n", index + 1);
        if (pass == 0) {
            printf("    </Outputs>\n");
            if (MODEL_STATES == 0) continue;
            printf("    <Derivatives>\n");
            for (int i = 0; i < MODEL_STATES; i++)
                printf("      <Unknown index=\"%d\"/>\n", first_state + MODEL_STATES + i);
            printf("    </Derivatives>\n");
        } else {
            for (int i = 0; i < 2 * MODEL_STATES; i++) printf("      <Unknown index=\"%d\"/>\n", first_state + i);
            printf("    </InitialUnknowns>\n");
        }
    }
    printf("  </ModelStructure>\n</fmiModelDescription>\n");
}

/* --- FMI 3.0 --- */

static void dimensions(int b) {
    const StateBlock *s = &state_blocks[b];
    if (s->size_offset == (size_t)-1) {
        if (s->rows != 1) printf("\n      <Dimension start=\"%d\"/>", s->rows);
        return;
    }
    int vr = 0;
    for (size_t i = 0; i < N_DECLARATIONS && declarations[i].offset != s->size_offset; i++) vr += declarations[i].dim;
    if (s->rows != 1) printf("\n      <Dimension start=\"%d\"/>", s->rows);
    printf("\n      <Dimension valueReference=\"%d\"/>", vr);
}

static void fmi3(const int used[N_UNITS]) {
    header("3.0", "instantiationToken");
    printf(">\n");
#ifndef MODEL_HAS_DO_STEP
    printf("  <ModelExchange modelIdentifier=\"%s\" canGetAndSetFMUState=\"true\" canSerializeFMUState=\"true\"/>\n",
           IDENTIFIER);
    const char *state_flags = " canGetAndSetFMUState=\"true\" canSerializeFMUState=\"true\"";
#else
    const char *state_flags = "";
#endif
    printf("  <CoSimulation modelIdentifier=\"%s\" canHandleVariableCommunicationStepSize=\"true\"%s/>\n", IDENTIFIER,
           state_flags);
    unit_definitions(used);
    printf("  <ModelVariables>\n");
    printf("    <Float64 name=\"time\" valueReference=\"%d\" causality=\"independent\" variability=\"continuous\""
           " description=\"Simulation time, s\"/>\n", VR_TIME);
    int vr = 0;
    for (size_t i = 0; i < N_DECLARATIONS; i++) {
        const Declaration *d = &declarations[i];
        const int structural = declaration_is_structural(d);
        const char *element = d->type == TYPE_STRING ? "String" : structural ? "UInt64"
                              : d->type == TYPE_INTEGER ? "Int32" : "Float64";
        for (int j = 0; j < d->dim; j++, vr++) {
            printf("    <%s", element);
            variable_attributes(d, j, vr, structural ? "structuralParameter" : causality_names[d->causality]);
            if (d->type == TYPE_STRING) {
                printf(">\n      <Start value=\"");
                xml_text(d->start_string);
                printf("\"/>\n    </String>\n");
                continue;
            }
            value_attributes(d, j, d->type == TYPE_INTEGER);
            printf("/>\n");
        }
    }
    if (MODEL_STATE_BLOCK_COUNT > 0)
        printf("    <!-- The continuous states, in the order of the state vector; their sizes follow the structural "
               "parameters, so an importer sees exactly the states in use. -->\n");
    for (int derivative = 0; derivative < 2; derivative++)
        for (int b = 0; b < MODEL_STATE_BLOCK_COUNT; b++) {
            printf("    <Float64 name=\"%s%s%s\" valueReference=\"%d\" causality=\"local\" variability=\"continuous\""
                   " initial=\"calculated\"", derivative ? "der(" : "", state_blocks[b].name, derivative ? ")" : "",
                   derivative ? VR_DERIVATIVE_BLOCK(b) : VR_BLOCK(b));
            if (derivative) printf(" derivative=\"%d\"", VR_BLOCK(b));
            else {
                printf(" description=\"");
                xml_text(state_blocks[b].description);
                printf("\"");
            }
            printf(">");
            dimensions(b);
            printf("\n    </Float64>\n");
        }
    printf("  </ModelVariables>\n  <ModelStructure>\n");
    for (int pass = 0; pass < 2; pass++) { /* Outputs, ContinuousStateDerivatives, then InitialUnknowns */
        vr = 0;
        for (size_t i = 0; i < N_DECLARATIONS; i++)
            for (int j = 0; j < declarations[i].dim; j++, vr++)
                if (declarations[i].causality == CAUSALITY_output)
                    printf("    <%s valueReference=\"%d\"/>\n", pass == 0 ? "Output" : "InitialUnknown", vr);
        for (int b = 0; b < MODEL_STATE_BLOCK_COUNT; b++)
            printf(pass == 0 ? "    <ContinuousStateDerivative valueReference=\"%d\"/>\n" : "", VR_DERIVATIVE_BLOCK(b));
    }
    for (int b = 0; b < MODEL_STATE_BLOCK_COUNT; b++)
        printf("    <InitialUnknown valueReference=\"%d\"/>\n    <InitialUnknown valueReference=\"%d\"/>\n", VR_BLOCK(b),
               VR_DERIVATIVE_BLOCK(b));
    printf("  </ModelStructure>\n");
#ifdef MODEL_CONTRACT
    printf("  <Annotations><Annotation type=\"" TOOL "\"><Contract name=\"%s\"/></Annotation></Annotations>\n",
           MODEL_CONTRACT);
#endif
    printf("</fmiModelDescription>\n");
}

int main(int argc, char **argv) {
    const int version = argc > 1 ? atoi(argv[1]) : 2;
    int used[N_UNITS] = {0};
    if (version != 2 && version != 3) {
        fprintf(stderr, "usage: modeldescription 2|3 > modelDescription.xml\n");
        return 2;
    }
    if (check_declaration(used)) return 1;
    if (version == 2) fmi2(used);
    else fmi3(used);
    return 0;
}
