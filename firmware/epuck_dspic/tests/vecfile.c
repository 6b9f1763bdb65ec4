/* vecfile.c: parses `name | message | bytes | fields` lines, with `hh*N` byte runs. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "vecfile.h"

static char *dup(const char *s)
{
    char *d = malloc(strlen(s) + 1);
    if (d)
        strcpy(d, s);
    return d;
}

static int parse_bytes(const char *s, uint8_t **out, size_t *n)
{
    size_t cap = 64, len = 0;
    uint8_t *b = malloc(cap);
    while (b && *s) {
        unsigned v;
        long run = 1;
        char *end;
        while (*s == ' ')
            s++;
        if (!*s)
            break;
        if (sscanf(s, "%2x", &v) != 1 || s[1] == 0)
            goto bad;
        s += 2;
        if (*s == '*') {
            run = strtol(s + 1, &end, 10);
            if (end == s + 1 || run < 1 || run > 1000000)
                goto bad;
            s = end;
        }
        if (*s && *s != ' ')
            goto bad;
        while (len + (size_t)run > cap) {
            uint8_t *nb = realloc(b, cap *= 2);
            if (!nb)
                goto bad;
            b = nb;
        }
        memset(b + len, (int)v, (size_t)run);
        len += (size_t)run;
    }
    *out = b;
    *n = len;
    return b ? 0 : -1;
bad:
    free(b);
    return -1;
}

int vec_load(const char *path, vec_t **out)
{
    FILE *f = fopen(path, "r");
    static char line[1 << 16];
    vec_t *v = NULL;
    int count = 0, cap = 0, lineno = 0;
    if (!f) {
        fprintf(stderr, "cannot open %s\n", path);
        return -1;
    }
    while (fgets(line, sizeof line, f)) {
        char *p[4], *s = line;
        int i;
        lineno++;
        line[strcspn(line, "\r\n")] = 0;
        while (*s == ' ')
            s++;
        if (!*s || *s == '#')
            continue;
        for (i = 0; i < 3; i++) {
            char *sep = strstr(s, " |");
            if (!sep)
                break;
            *sep = 0;
            p[i] = s;
            s = sep + 2;
            if (*s == ' ')
                s++;
        }
        if (i != 3) {
            fprintf(stderr, "%s:%d: want four fields\n", path, lineno);
            fclose(f);
            return -1;
        }
        p[3] = s;
        if (count == cap) {
            vec_t *nv = realloc(v, sizeof *v * (size_t)(cap = cap ? 2 * cap : 256));
            if (!nv)
                break;
            v = nv;
        }
        memset(&v[count], 0, sizeof v[count]);
        snprintf(v[count].name, sizeof v[count].name, "%s", p[0]);
        snprintf(v[count].message, sizeof v[count].message, "%s", p[1]);
        if (parse_bytes(p[2], &v[count].data, &v[count].n) != 0) {
            fprintf(stderr, "%s:%d: bad bytes\n", path, lineno);
            fclose(f);
            return -1;
        }
        v[count].fields = dup(p[3]);
        v[count].line = lineno;
        count++;
    }
    fclose(f);
    *out = v;
    return count;
}

void vec_free(vec_t *v, int count)
{
    int i;
    for (i = 0; i < count; i++) {
        free(v[i].data);
        free(v[i].fields);
    }
    free(v);
}

int vec_field(const vec_t *v, const char *key, char *buf, size_t max)
{
    const char *s = v->fields;
    size_t klen = strlen(key);
    while (*s) {
        const char *eq = strchr(s, '=');
        int match;
        size_t o = 0;
        if (!eq)
            return 0;
        match = (size_t)(eq - s) == klen && strncmp(s, key, klen) == 0;
        s = eq + 1;
        if (*s == '"') {
            for (s++; *s && *s != '"'; s++) {
                if (*s == '\\' && s[1])
                    s++;
                if (match && o + 1 < max)
                    buf[o++] = *s;
            }
            if (*s)
                s++;
        } else {
            for (; *s && *s != ' '; s++)
                if (match && o + 1 < max)
                    buf[o++] = *s;
        }
        if (match) {
            buf[o] = 0;
            return 1;
        }
        while (*s == ' ')
            s++;
    }
    return 0;
}

int vec_ints(const vec_t *v, const char *key, long *vals, int max)
{
    char buf[1024], *s = buf, *end;
    int n = 0;
    if (!vec_field(v, key, buf, sizeof buf))
        return 0;
    while (n < max) {
        vals[n++] = strtol(s, &end, 10);
        if (*end != ',')
            break;
        s = end + 1;
    }
    return n;
}

const vec_t *vec_find(const vec_t *v, int count, const char *name)
{
    int i;
    for (i = 0; i < count; i++)
        if (strcmp(v[i].name, name) == 0)
            return &v[i];
    return NULL;
}
