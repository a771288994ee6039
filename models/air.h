/* Properties of air shared by every component. SI units. */
#ifndef AIR_H
#define AIR_H

/* Specific gas constant of dry air, J/(kg K): R_universal 8.314462 / M 0.0289647 kg/mol. */
#define AIR_GAS_CONSTANT 287.05
/* Ratio of specific heats of dry air near room temperature (diatomic ideal gas). */
#define AIR_GAMMA 1.4
/* ISO 8778 standard reference atmosphere, used by ISO 6358 sonic conductances. */
#define ISO8778_DENSITY 1.185      /* kg/m^3 */
#define ISO8778_TEMPERATURE 293.15 /* K */

#endif
