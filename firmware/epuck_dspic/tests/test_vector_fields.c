/* test_vector_fields.c: the C side of the codec check on serial.vec: every vector's bytes
 * decode, with the firmware's own parsing rules, to its listed fields, and every reject=
 * vector is malformed for the stated reason. */
#include <stdio.h>
#include <string.h>
#include "t.h"
#include "vecfile.h"
#include "epk_internal.h"
#include "stream_rx.h"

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
    long args[6][64];
    int nargs[6] = { 0 }, used[6] = { 0 }, k;
    static const char setters[] = "DLPWxs";
    size_t i = 0;
    int terminated = 0;
    for (k = 0; k < 6; k++) {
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
        if (need == 2u && 256 - b == 's' && i + 1 < v->n && (v->data[i + 1] & 0x08u))
            need = 3;                   /* -'s' with a byte budget (serial.md 9) */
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
    for (k = 0; k < 6; k++)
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

static const char *type_name(uint8_t t)
{
    static const char *const names[] = { "", "sensors", "image", "info", "reply" };
    return t >= 1 && t <= 4 ? names[t] : "?";
}

static int field_is(const vec_t *v, const char *key, long want)
{
    long x;
    return vec_ints(v, key, &x, 1) == 1 && x == want;
}

/* One packet: header, CRC, the listed fields, and the core's CRC agrees with the test's. */
static const char *check_stream_pkt(const vec_t *v)
{
    srx_packet p;
    char type[16];
    long x[8];
    uint8_t again[1200];
    const char *why = srx_check(v->data, v->n, &p);
    int16_t prox[8];
    int i;
    if (*why)
        return why;
    if (epk_crc16(0xffffu, v->data, (uint16_t)(v->n - 2)) != srx_crc16(v->data, v->n - 2))
        return "core CRC differs";
    if (!vec_field(v, "type", type, sizeof type) || strcmp(type, type_name(p.type)) != 0 ||
        !field_is(v, "seq", p.seq) || !field_is(v, "len", p.len))
        return "header fields differ";
    if (p.type == SRX_SENSORS && p.len >= 12) {
        srx_prox(p.payload, prox);
        if (vec_ints(v, "prox", x, 8) != 8)
            return "no prox";
        for (i = 0; i < 8; i++)
            if (x[i] != prox[i])
                return "prox differs";
    }
    if (p.type == SRX_SENSORS && (p.len == 4 || p.len == 16) &&
        (vec_ints(v, "steps", x, 2) != 2 ||
         x[0] != (int16_t)(p.payload[p.len - 4] | p.payload[p.len - 3] << 8) ||
         x[1] != (int16_t)(p.payload[p.len - 2] | p.payload[p.len - 1] << 8)))
        return "steps differ";
    if (p.type == SRX_INFO &&
        (!field_is(v, "rate", p.payload[1]) || !field_is(v, "flags", p.payload[2]) ||
         !field_is(v, "frame_bytes", p.payload[8] | p.payload[9] << 8) ||
         !field_is(v, "orientation", p.payload[10]) || !field_is(v, "version", p.payload[0]) ||
         (p.len == 12 && !field_is(v, "budget", p.payload[11]))))
        return "info differs";
    if (p.type == SRX_IMAGE &&
        (!field_is(v, "offset", p.payload[0] | p.payload[1] << 8) ||
         !field_is(v, "data_len", p.len - 2) || !field_is(v, "byte0", p.payload[2])))
        return "image differs";
    if (srx_encode(p.type, p.seq, p.payload, p.len, again) != v->n || memcmp(again, v->data, v->n))
        return "re-encoding differs";
    return "";
}

/* Whole packets back to back, of the listed types and sequence numbers. */
static const char *check_stream(const vec_t *v)
{
    srx rx;
    srx_packet p;
    long seqs[64];
    char types[512], got[512] = "";
    int n = 0, want;
    memset(&rx, 0, sizeof rx);
    want = vec_ints(v, "seqs", seqs, 64);
    if (!srx_feed(&rx, v->data, v->n))
        return "too long";
    while (srx_next(&rx, &p)) {
        if (n >= want || seqs[n] != p.seq)
            return "seqs differ";
        snprintf(got + strlen(got), sizeof got - strlen(got), "%s%s", n ? "," : "",
                 type_name(p.type));
        n++;
    }
    if (rx.n || rx.skipped || n != want || !field_is(v, "packets", n))
        return "not whole packets";
    if (!vec_field(v, "types", types, sizeof types) || strcmp(types, got) != 0)
        return "types differ";
    return "";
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
        else if (strcmp(v[i].message, "serial.stream.pkt") == 0)
            why = check_stream_pkt(&v[i]);
        else if (strcmp(v[i].message, "serial.stream") == 0)
            why = check_stream(&v[i]);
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
