/* Defaults of the optional model hooks of fmu_base.h (docs/design.md §7.1).
 *
 * A model defines only the hooks it uses; the build (package.py) writes FMU_HAS_<HOOK> into
 * fmu_variables.h for each hook the spec says the model defines, and every other hook takes
 * its default here. A hook both defined and defaulted fails to link (duplicate symbol), one
 * neither defined nor defaulted too (undefined symbol): the spec and the C cannot disagree.
 * model_do_step has no default. The four FMU-state hooks go together: FMU_HAS_MODEL_STATE. */
#include "fmu_base.h"

#ifndef FMU_HAS_MODEL_DATA_SIZE
size_t model_data_size(void) { return 0; /* no model memory: inst->model is NULL */ }
#endif

#ifndef FMU_HAS_MODEL_INSTANTIATE
int model_instantiate(fmu_instance *inst, char *why, size_t why_size) {
    (void)inst, (void)why, (void)why_size; /* nothing kept for the instance's life */
    return 0;
}
#endif

#ifndef FMU_HAS_MODEL_INIT
void model_init(fmu_instance *inst) { (void)inst; }
#endif

#ifndef FMU_HAS_MODEL_FREE
void model_free(fmu_instance *inst) { (void)inst; /* nothing allocated */ }
#endif

#ifndef FMU_HAS_MODEL_EXIT_INITIALIZATION
fmu_status model_exit_initialization(fmu_instance *inst) {
    (void)inst; /* no parameter rules beyond the declared types */
    return FMU_OK;
}
#endif

#ifndef FMU_HAS_MODEL_GET
int model_get(fmu_instance *inst, unsigned vr, double *value) {
    (void)inst, (void)vr, (void)value; /* every variable reads its stored value */
    return 0;
}
#endif

#ifndef FMU_HAS_MODEL_VALUES_CHANGED
void model_values_changed(fmu_instance *inst, int inputs, int parameters) {
    (void)inst, (void)inputs, (void)parameters; /* no feedthrough: outputs change in doStep */
}
#endif

#ifndef FMU_HAS_MODEL_SET_INPUT_DERIVATIVE
/* canInterpolateInputs = false (package.py requires the hook otherwise). */
fmu_status model_set_input_derivative(fmu_instance *inst, unsigned vr, int order, double value) {
    (void)vr, (void)order, (void)value;
    return fmu_error(inst, "input derivatives are not used (canInterpolateInputs = false): "
                     "the FMU samples its inputs at the communication points");
}
#endif

#ifndef FMU_HAS_MODEL_GET_OUTPUT_DERIVATIVE
/* maxOutputDerivativeOrder = 0 (package.py requires the hook otherwise): fmu_base refuses
 * every call before reaching here. */
fmu_status model_get_output_derivative(fmu_instance *inst, unsigned vr, int order,
                                       double *value) {
    (void)vr, (void)order, (void)value;
    return fmu_error(inst, "output derivatives are not provided");
}
#endif

#ifndef FMU_HAS_MODEL_STATE
/* No dynamic model state: the FMU state is the instance's values, phase and time. */
size_t model_snapshot_size(void) { return 0; }
void model_save(const fmu_instance *inst, unsigned char *blob) { (void)inst, (void)blob; }
int model_check(const fmu_instance *inst, const unsigned char *blob, const double *values,
                const unsigned char *user_set, int phase, char *why, size_t why_size) {
    (void)inst, (void)blob, (void)values, (void)user_set, (void)phase, (void)why, (void)why_size;
    return 0;
}
void model_load(fmu_instance *inst, const unsigned char *blob) { (void)inst, (void)blob; }
#endif
