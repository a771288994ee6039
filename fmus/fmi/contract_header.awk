# Turns a plant contract fmus/contracts/<plant>.csv into a C header: the interface variables as an X-macro list in
# the form of fmus/fmi/model.h, so that the plant FMU's config.h (and the rig adapter) take its inputs and outputs
# from the one CSV.   usage: awk -f contract_header.awk fmus/contracts/<plant>.csv > contract_<plant>.h
#   CONTRACT_<PLANT>_VARIABLES(X, A): X(type, field, "name", causality, continuous, "unit", start, min, max, "description")
#   CONTRACT_<PLANT>_ROLES(R):        R(field, "name", causality, "role", "reference")
# field is the name with '.' replaced by '_' (vr_<field>); empty start/min/max are 0 (min = max: no range).
# Options (the rig adapter's view of a contract, Makefile "the rig"): -v omit_role=ROLE leaves out the variables of
# that role; -v prefix=NAME names the lists NAME_VARIABLES, NAME_ROLES (default CONTRACT_<PLANT>)
# and NAME_NAME the contract's name.
function fail(message) { print FILENAME ":" FNR ": " message > "/dev/stderr"; failed = 1; exit 1 }
function c_string(s) { gsub(/\\/, "\\\\", s); gsub(/"/, "\\\"", s); return "\"" s "\"" }
function number(s) { return s == "" ? "0" : s }
# split one CSV record into f[1..n] (RFC 4180 quoting: "a, b" and "" inside quotes); returns n
function split_csv(line, f,   n, i, c, quoted, field) {
    n = 0; field = ""; quoted = 0
    for (i = 1; i <= length(line); i++) {
        c = substr(line, i, 1)
        if (quoted) {
            if (c == "\"" && substr(line, i + 1, 1) == "\"") { field = field "\""; i++ }
            else if (c == "\"") quoted = 0
            else field = field c
        } else if (c == "\"") quoted = 1
        else if (c == ",") { f[++n] = field; field = "" }
        else field = field c
    }
    f[++n] = field
    return n
}
BEGIN { plant = ARGV[1]; sub(/.*\//, "", plant); sub(/\.csv$/, "", plant); PLANT = toupper(plant)
        PREFIX = prefix != "" ? prefix : "CONTRACT_" PLANT }
{ sub(/\r$/, "") }
/^#/ || !NF { next }
!ncol {
    ncol = split_csv($0, h)
    for (i = 1; i <= ncol; i++) col[h[i]] = i
    split("name causality type unit role reference description start min max", need, " ")
    for (i in need) if (!(need[i] in col)) fail("no column " need[i])
    next
}
{
    if (split_csv($0, f) != ncol) fail("expected " ncol " fields")
    name = f[col["name"]]; causality = f[col["causality"]]; type = toupper(f[col["type"]])
    if (causality != "input" && causality != "output") fail(name ": causality must be input or output")
    if (type != "REAL" && type != "INTEGER") fail(name ": type must be Real or Integer")
    if (omit_role != "" && f[col["role"]] == omit_role) next
    field = name; gsub(/\./, "_", field)
    unit = f[col["unit"]] == "" ? "1" : f[col["unit"]]
    n++
    x[n] = sprintf("    X(%s, %s, %s, %s, continuous, %s, %s, %s, %s, %s)", type, field, c_string(name), causality,
                   c_string(unit), number(f[col["start"]]), number(f[col["min"]]), number(f[col["max"]]),
                   c_string(f[col["description"]]))
    r[n] = sprintf("    R(%s, %s, %s, %s, %s)", field, c_string(name), causality, c_string(f[col["role"]]),
                   c_string(f[col["reference"]]))
}
function list(macro, args, rows,   i) {
    printf "#define %s_%s(%s)", PREFIX, macro, args
    for (i = 1; i <= n; i++) printf " \\\n%s", rows[i]
    printf "\n\n"
}
END {
    if (failed) exit 1
    if (!n) { print FILENAME ": no variables" > "/dev/stderr"; exit 1 }
    printf "/* Generated from fmus/contracts/%s.csv by fmus/fmi/contract_header.awk%s; edit the CSV, not this file. */\n",
           plant, omit_role != "" ? " without its variables of role " omit_role : ""
    printf "#ifndef %s_H\n#define %s_H\n\n", PREFIX, PREFIX
    if (prefix != "") printf "#define %s_NAME \"%s\"\n\n", PREFIX, plant
    list("VARIABLES", "X, A", x)
    list("ROLES", "R", r)
    printf "#endif\n"
}
