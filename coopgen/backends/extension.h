/* The Python extension over a system's generated C (coopgen.backends.c_extension): what one
 * function of the contract looks like to the glue in extension.c. A generated table of entries
 * (one adapter per function, calling it with its arguments in contract order) sits between this
 * header and extension.c. */
#ifndef COOPGEN_EXTENSION_H
#define COOPGEN_EXTENSION_H

#define EXT_MAX_ARGS 8

struct entry {
    const char *name;
    int (*call)(const double *const *in, double *const *out); /* the function, in contract order */
    int n_in, n_out;
    long in_len[EXT_MAX_ARGS];             /* doubles per input */
    int out_ndim[EXT_MAX_ARGS];            /* 1 (a vector) or 2 (a matrix) */
    long out_shape[EXT_MAX_ARGS][2];       /* as the runtime returns it */
};

#endif
