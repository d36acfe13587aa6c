/* The FMI 2.0 calls that the small foreign test units (linear_air_spring.c, crashing_unit.c) accept and do nothing
 * for: each returns fmi2OK. Their own parts define the rest; fmi2_unsupported.h refuses what they do not offer. */
#ifndef FMI2_TRIVIAL_H
#define FMI2_TRIVIAL_H

#include "fmi2Functions.h"

#define OK(sig) sig { return fmi2OK; }
OK(fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]))
OK(fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean a, fmi2Real b, fmi2Real t0, fmi2Boolean d, fmi2Real e))
OK(fmi2Status fmi2EnterInitializationMode(fmi2Component c))
OK(fmi2Status fmi2ExitInitializationMode(fmi2Component c))
OK(fmi2Status fmi2Terminate(fmi2Component c))

#endif
