/* An FMU that does nothing, built by the native toolchain on the same FMI layers as
 * CarbodyVertical (benchmarks/bench_fmu.py): its steps per second through a host are the
 * host's floor, the cost of the calls themselves. 8 Real inputs, 3 Real outputs. Every hook
 * but model_do_step takes its default (common/model_defaults.c). */
#include "fmu_base.h"

fmu_status model_do_step(fmu_instance *inst, double t, double h) {
    (void)inst, (void)t, (void)h;
    return FMU_OK;
}
