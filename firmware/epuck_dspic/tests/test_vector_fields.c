/* test_vector_fields.c: the C side of the codec check on serial.vec: every vector's bytes
 * decode, with the firmware's own parsing rules, to its listed fields, and every reject=
 * vector is malformed for the stated reason. */
#include <stdio.h>
#include <string.h>
#include "t.h"
#include "vecfile.h"
#include "epk_internal.h"

static int reply_size(char letter)
{
    switch (letter) {
    case 'a': case 'M': case 'u': case 'y': return 6;
    case 'A': return 12;
    case 'E': case 'Q': return 4;
    case 'N': case 'O': return 16;
    default: return -1;
    }
}

/* Walks a binary batch; returns "" when it matches cmds/args/terminated, else the reason. */
static const char *check_bin_req(const vec_t *v)
{
    char cmds[256] = "", want[256] = "", key[8];
    long args[5][64];
    int nargs[5] = { 0 }, used[5] = { 0 }, k;
    static const char setters[] = "DLPWx";
    size_t i = 0;
    int terminated = 0;
    for (k = 0; k < 5; k++) {
        snprintf(key, sizeof key, "args_%c", setters[k] | 0x20);
        nargs[k] = vec_ints(v, key, args[k], 64);
    }
    while (i < v->n) {
        uint8_t b = v->data[i++], need;
        const char *s;
        if (b == 0) {
            terminated = 1;
            break;
        }
        if (!(b & 0x80u) || (need = epk_bin_args((uint8_t)(256u - b))) == 0xffu)
            return "bad_command";
        snprintf(cmds + strlen(cmds), sizeof cmds - strlen(cmds), "%s%c", *cmds ? "," : "",
                 256 - b);
        if (i + need > v->n)
            return "truncated";
        s = strchr(setters, 256 - b);
        if (s) {
            int si = (int)(s - setters), per = (*s == 'D' || *s == 'P') ? 2 : (*s == 'x' ? 1 : need);
            for (k = 0; k < per; k++) {
                long val = (per == need) ? v->data[i + k]
                                         : (long)(int16_t)(uint16_t)(v->data[i + 2 * k] |
                                                                    v->data[i + 2 * k + 1] << 8);
                if (*s == 'x')
                    val = (long)(v->data[i] | v->data[i + 1] << 8);
                if (used[si] >= nargs[si] || args[si][used[si]++] != val)
                    return "args differ";
            }
        }
        i += need;
    }
    if (!vec_field(v, "cmds", want, sizeof want) || strcmp(want, cmds) != 0)
        return "cmds differ";
    for (k = 0; k < 5; k++)
        if (used[k] != nargs[k])
            return "args left over";
    if (vec_ints(v, "terminated", args[0], 1) != 1 || args[0][0] != terminated)
        return "terminated differs";
    return "";
}

static int is_known(const uint8_t *line, size_t len)
{
    char c = (char)(line[0] & ~0x20), c2 = len > 1 ? (char)(line[1] & ~0x20) : 0;
    if (line[0] == '#')
        return c2 == 'W' || c2 == 'E';
    return strchr("ABCDEFHIJKLMNOPQRSTUV", c) != NULL && c != 0;
}

static const char *check_ascii_req(const vec_t *v)
{
    char text[128], cmd[8];
    long args[8];
    int32_t got[8];
    int na, i;
    size_t start = 0, end = v->n, len;
    while (start < v->n && (v->data[start] == '\r' || v->data[start] == '\n'))
        start++;
    for (end = start; end < v->n && v->data[end] != '\r' && v->data[end] != '\n'; end++)
        ;
    len = end - start;
    if (end == v->n)
        return "no_terminator";
    if (len > EPK_LINE_MAX)
        return "too_long";
    if (len && !is_known(v->data + start, len))
        return "bad_command";
    if (!vec_field(v, "text", text, sizeof text) || strlen(text) != len ||
        memcmp(text, v->data + start, len) != 0)
        return "text differs";
    if (!vec_field(v, "cmd", cmd, sizeof cmd))
        return "no cmd";
    if ((cmd[0] & ~0x20) != (text[0] & ~0x20) && cmd[0] != text[0])
        return "cmd differs";
    na = vec_ints(v, "args", args, 8);
    i = epk_parse_args(text + strlen(cmd), got, 8);
    if (i != na)
        return "arg count differs";
    for (i = 0; i < na; i++)
        if (args[i] != (got[i] > 32767 ? 32767 : (got[i] < -32768 ? -32768 : got[i])))
            return "arg differs";
    return "";
}

static const char *check_bin_reply(const vec_t *v)
{
    char cmds[256], *c;
    size_t need = 0;
    if (!vec_field(v, "cmds", cmds, sizeof cmds))
        return "no cmds";
    for (c = cmds; *c; c++) {
        if (*c == ',')
            continue;
        if (*c == 'I') {
            if (need + 3 > v->n)
                return "bad_size";
            need += 3u + (size_t)v->data[need + 1] * v->data[need + 2] * (v->data[need] ? 2u : 1u);
        } else {
            need += (size_t)reply_size(*c);
        }
    }
    return need == v->n ? "" : "bad_size";
}

static const char *check_ascii_reply(const vec_t *v)
{
    char key[16], line[512];
    long lines;
    size_t pos = 0;
    int i;
    if (v->n < 2 || v->data[v->n - 2] != '\r' || v->data[v->n - 1] != '\n')
        return "bad_format";
    if (vec_ints(v, "lines", &lines, 1) != 1)
        return "bad_format";        /* the malformed ones carry no fields */
    for (i = 1; i <= lines; i++) {
        size_t len;
        snprintf(key, sizeof key, "line%d", i);
        if (!vec_field(v, key, line, sizeof line))
            return "line missing";
        len = strlen(line);
        if (pos + len + 2 > v->n || memcmp(v->data + pos, line, len) != 0 ||
            memcmp(v->data + pos + len, "\r\n", 2) != 0)
            return "line differs";
        pos += len + 2;
    }
    return pos == v->n ? "" : "extra bytes";
}

TEST(vectors_fields_match_bytes)
{
    vec_t *v;
    int n = vec_load(EPK_VECTORS, &v), i, bad = 0, checked = 0;
    CHECK(n > 100);
    for (i = 0; i < n; i++) {
        const char *why;
        char reject[32] = "";
        (void)vec_field(&v[i], "reject", reject, sizeof reject);
        if (strcmp(v[i].message, "serial.bin.req") == 0)
            why = check_bin_req(&v[i]);
        else if (strcmp(v[i].message, "serial.ascii.req") == 0)
            why = check_ascii_req(&v[i]);
        else if (strcmp(v[i].message, "serial.bin.reply") == 0)
            why = check_bin_reply(&v[i]);
        else if (strcmp(v[i].message, "serial.ascii.reply") == 0)
            why = check_ascii_reply(&v[i]);
        else
            continue;
        checked++;
        if (strcmp(why, reject) != 0) {
            fprintf(stderr, "  %s (line %d): %s, want %s\n", v[i].name, v[i].line,
                    *why ? why : "decodes", *reject ? reject : "decodes");
            bad++;
        }
    }
    vec_free(v, n);
    CHECK_INT(bad, 0);
    CHECK(checked > 200);
}
