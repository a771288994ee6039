# Turns the valve calibration tables models/valves/<name>.csv (opening, sonic conductance in dm3/(s bar), critical
# ratio) into C arrays in SI units, padded to VALVE_TABLE_MAX rows. The CSV files stay the one source of the
# tables: the FMUs compile this header, the Python controllers read the CSV files.
# usage: awk -v max=8 -f valve_tables.awk models/valves/*.csv > valve_tables.h
FNR == 1 {
    if (name != "") emit()
    name = FILENAME; sub(/.*\//, "", name); sub(/\.csv$/, "", name); name = toupper(name)
    n = 0; header = 0
}
/^#/ { next }
!header { header = 1; next }
NF { split($0, f, ","); n++; o[n] = f[1]; c[n] = f[2] * 1e-8; b[n] = f[3] }
END {
    if (name != "") emit()
}
function emit(   i, s) {
    if (n > max) { print "valve table " name " has " n " rows, more than " max > "/dev/stderr"; exit 1 }
    printf "#define VALVE_%s_POINTS %d\n", name, n
    printf "static const double VALVE_%s_OPENING[%d] = {", name, max
    for (i = 1; i <= max; i++) printf "%s%.17g", (i > 1 ? ", " : ""), (i <= n ? o[i] : o[n])
    printf "};\nstatic const double VALVE_%s_CONDUCTANCE[%d] = {", name, max
    for (i = 1; i <= max; i++) printf "%s%.17g", (i > 1 ? ", " : ""), (i <= n ? c[i] : c[n])
    printf "};\nstatic const double VALVE_%s_CRITICAL_RATIO[%d] = {", name, max
    for (i = 1; i <= max; i++) printf "%s%.17g", (i > 1 ? ", " : ""), (i <= n ? b[i] : b[n])
    printf "};\n"
}
