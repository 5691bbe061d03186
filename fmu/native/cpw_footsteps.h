/* cpwalk: the footstep-plan parser of the native FMUs (issue 15).
 *
 * Reads the JSON footstep format of cpmodel.footsteps (docs/footsteps.md) and writes the
 * table of phase records (cpmodel.cp_system.RECORD_FIELDS, 10 doubles per row, row-major),
 * the same table, bit for bit, as cpmodel.footsteps.FootstepPlan.records(). Data input
 * only: bookkeeping and copying, no geometry (the plan rules are the generated
 * footstep_rules Function).
 *
 * Strict and bounded: the JSON grammar (RFC 8259) is checked by hand, numbers are converted
 * independently of the C locale (correctly rounded, as Python's float()), the text is at
 * most CPW_FS_MAX_TEXT_BYTES bytes of UTF-8, numbers at most CPW_FS_MAX_NUMBER_LENGTH
 * characters, at most CPW_FS_MAX_STEPS steps; no recursion, no heap, no global state (the
 * parser is reentrant; the locale's decimal point is read with localeconv()).
 *
 * Needs cpw_footsteps_limits.h, generated from cpmodel.footsteps.LIMITS by
 * fmu/footsteps_codegen.py (the ranges and their message texts).
 */
#ifndef CPW_FOOTSTEPS_H
#define CPW_FOOTSTEPS_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Number of fields of a phase record (cpmodel.cp_system.RECORD_FIELDS). */
#define CPW_FS_RECORD_FIELDS 10

/* The scalar parameters a plan's missing keys default to (cpmodel.footsteps.PlanDefaults);
 * the caller has validated them (cpw_validate_parameters). */
typedef struct {
    double step_width;      /* [m] default start stance: feet at y = +-step_width / 2 */
    double step_time;       /* [s] */
    double swing_height;    /* [m] */
    double initial_ds_time; /* [s] */
    double final_ds_time;   /* [s] */
} cpw_footstep_defaults;

/* Parse the NUL-terminated UTF-8 `text` (a footstep plan in JSON).
 *
 * records: NULL to validate and count only, else room for max_rows rows of
 * CPW_FS_RECORD_FIELDS doubles; n_rows: the number of rows of the plan (set on success).
 * Returns 0 on success, 1 with a message in err (NUL-terminated, truncated to err_len) that
 * names the step and the key or rule, e.g. "`steps[3].x` must be in [-10000, 10000] m, got
 * 20000 (at byte 97)"; records are then unspecified. */
int cpw_footsteps_parse(const char *text, const cpw_footstep_defaults *d, double *records,
                        int max_rows, int *n_rows, char *err, size_t err_len);

#ifdef __cplusplus
}
#endif

#endif
