/* vecfile.h: reader of the golden vector files (protocol/vectors/README.md format). */
#ifndef VECFILE_H
#define VECFILE_H

#include <stddef.h>
#include <stdint.h>

typedef struct {
    char name[64];
    char message[40];
    uint8_t *data;
    size_t n;
    char *fields;           /* the raw `key=value ...` text */
    int line;
} vec_t;

/* Loads every vector; returns the count, or -1 with a message on stderr. */
int vec_load(const char *path, vec_t **out);
void vec_free(vec_t *v, int count);
/* Value of field `key` (strings unquoted and unescaped) into buf; 1 if present. */
int vec_field(const vec_t *v, const char *key, char *buf, size_t max);
/* Integer or integer-list field; returns the number of values, 0 if absent. */
int vec_ints(const vec_t *v, const char *key, long *vals, int max);
const vec_t *vec_find(const vec_t *v, int count, const char *name);

#endif
