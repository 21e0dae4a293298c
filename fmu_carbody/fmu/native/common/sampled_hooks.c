/* The hooks every sampled controller FMU shares (docs/design.md §9.2): SkyhookController and
 * LinearController hold their outputs over a step, so a change of the inputs changes nothing
 * until the next doStep, and they neither use input derivatives nor provide output ones. */
#include "fmu_base.h"

void model_values_changed(fmu_instance *inst, int inputs, int parameters) {
    (void)inst, (void)inputs, (void)parameters; /* no feedthrough: outputs change in doStep */
}

fmu_status model_set_input_derivative(fmu_instance *inst, unsigned vr, int order, double value) {
    (void)vr, (void)order, (void)value;
    return fmu_error(inst, "input derivatives are not used (canInterpolateInputs = false): "
                     "the controller samples its inputs at the communication points");
}

fmu_status model_get_output_derivative(fmu_instance *inst, unsigned vr, int order,
                                       double *value) {
    (void)vr, (void)order, (void)value; /* maxOutputDerivativeOrder = 0: not reached */
    return fmu_error(inst, "output derivatives are not provided");
}
