#include "chamber.h"

#include <stdio.h>

#include "air.h"

int chamber_check(const ChamberParams *p, char *message, size_t size) {
    if (p->heat < CHAMBER_ISOTHERMAL || p->heat > CHAMBER_CONVECTIVE) {
        snprintf(message, size, "chamber_heat_model = %d is outside [0, 2]", p->heat);
        return 1;
    }
    if (!(p->polytropic_exponent >= 1.0 && p->polytropic_exponent <= AIR_GAMMA)) {
        snprintf(message, size, "chamber_polytropic_exponent = %g is outside [1, %g]", p->polytropic_exponent, AIR_GAMMA);
        return 1;
    }
    if (!(p->heat_conductance >= 0.0)) {
        snprintf(message, size, "chamber_heat_conductance = %g W/K must be >= 0", p->heat_conductance);
        return 1;
    }
    return 0;
}

void chamber_derivatives(const ChamberParams *p, const double *x, double m_flow, double T_in, double V, double dVdt,
                         double *dx) {
    const double R = AIR_GAS_CONSTANT, g = AIR_GAMMA;
    const double P = x[0], T = x[1];
    switch (p->heat) {
    case CHAMBER_CONVECTIVE: {
        const double Tm = m_flow > 0.0 ? T_in : T;
        const double Q = p->heat_conductance * (p->wall_temperature - T);
        dx[0] = g / V * (R * Tm * m_flow - P * dVdt) + (g - 1.0) / V * Q;
        dx[1] = T / (P * V) * ((1.0 - g) * dVdt * P + R * (g * Tm - T) * m_flow + (g - 1.0) * Q);
        break;
    }
    case CHAMBER_POLYTROPIC:
        dx[0] = p->polytropic_exponent * (R * p->wall_temperature * m_flow - P * dVdt) / V;
        dx[1] = 0.0;
        break;
    default:
        dx[0] = (R * p->wall_temperature * m_flow - P * dVdt) / V;
        dx[1] = 0.0;
    }
}

double chamber_mass(const double *x, double V) { return x[0] * V / (AIR_GAS_CONSTANT * x[1]); }
