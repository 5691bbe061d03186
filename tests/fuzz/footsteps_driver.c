/* Fuzz driver of the footstep parser (tests/fuzz/footsteps.py): reads cases from stdin as
 * [uint32 little-endian length][bytes], copies each into a heap buffer of exactly
 * length + 1 bytes (so AddressSanitizer sees any read past the text), parses it twice (count,
 * then into a table of exactly n_rows rows) and prints one line per case:
 * "ok <n_rows> <record values as %a ...>" or "error <message>". With --locale it first
 * sets the environment's locale (LC_ALL etc.) and prints "decimal_point <text>". */
#include <locale.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cpw_footsteps.h"

int main(int argc, char **argv) {
    const cpw_footstep_defaults d = {0.2, 0.8, 0.05, 0.8, 2.0};
    if (argc > 1 && strcmp(argv[1], "--locale") == 0) { /* the environment's locale */
        if (setlocale(LC_ALL, "") == NULL) return 4;
        printf("decimal_point %s\n", localeconv()->decimal_point);
    }
    unsigned char head[4];
    while (fread(head, 1, 4, stdin) == 4) {
        size_t n = (size_t)head[0] | (size_t)head[1] << 8 | (size_t)head[2] << 16 |
                   (size_t)head[3] << 24;
        char *text = malloc(n + 1), err[300];
        double *rec;
        int rows = -1, rows2 = -1, k;
        if (text == NULL || fread(text, 1, n, stdin) != n) return 2;
        text[n] = '\0';
        if (cpw_footsteps_parse(text, &d, NULL, 0, &rows, err, sizeof err)) {
            printf("error %s\n", err);
        } else {
            rec = malloc(sizeof(double) * 10 * (size_t)(rows > 0 ? rows : 1));
            if (rec == NULL) return 2;
            if (cpw_footsteps_parse(text, &d, rec, rows, &rows2, err, sizeof err) ||
                rows2 != rows) return 3;
            printf("ok %d", rows);
            for (k = 0; k < 10 * rows; ++k) printf(" %a", rec[k]);
            printf("\n");
            free(rec);
        }
        free(text);
        fflush(stdout);
    }
    return 0;
}
