/* epk_parser.c: the byte-at-a-time request parser (serial.md §2-4): mode selection, ASCII
 * line assembly with its length bound, binary batches and their arguments. Never blocks. */
#include "epk_internal.h"

static void start_binary_command(epk_ctx *c, uint8_t b)
{
    uint8_t letter = (uint8_t)(256u - b);
    uint8_t need = epk_bin_args(letter);
    if (need == 0xffu) {
        c->err.unknown++;       /* stock: silently ignored */
        return;
    }
    c->bin_code = letter;
    c->bin_need = need;
    c->bin_have = 0;
    if (need == 0)
        epk_bin_exec(c);
    else
        c->pstate = EPK_P_BIN_ARGS;
}

static void end_batch(epk_ctx *c)
{
    c->pstate = EPK_P_IDLE;
    epk_out_commit(c);          /* nothing is sent when no getter replied */
}

void epk_parse_byte(epk_ctx *c, uint8_t b)
{
    switch (c->pstate) {
    case EPK_P_IDLE:
        if (b == 0 || b == '\r' || b == '\n')
            return;
        if (b & 0x80u) {
            c->pstate = EPK_P_BIN_CMD;
            start_binary_command(c, b);
        } else {
            c->pstate = EPK_P_LINE;
            c->line[0] = (char)b;
            c->line_len = 1;
        }
        return;
    case EPK_P_LINE:
        if (b == '\r' || b == '\n') {
            c->line[c->line_len] = 0;
            c->pstate = EPK_P_IDLE;
            epk_ascii_dispatch(c);
        } else if (c->line_len < EPK_LINE_MAX) {
            c->line[c->line_len++] = (char)b;
        } else {
            c->pstate = EPK_P_DISCARD;
        }
        return;
    case EPK_P_DISCARD:
        if (b == '\r' || b == '\n') {
            c->pstate = EPK_P_IDLE;
            epk_ascii_line_too_long(c);
        }
        return;
    case EPK_P_BIN_CMD:
        if (b == 0)
            end_batch(c);
        else if (b & 0x80u)
            start_binary_command(c, b);
        else
            c->err.unknown++;   /* a positive byte where a command is expected */
        return;
    case EPK_P_BIN_ARGS:
        c->bin_args[c->bin_have++] = b;
        if (c->bin_have >= c->bin_need) {
            c->pstate = EPK_P_BIN_CMD;
            epk_bin_exec(c);
        }
        return;
    default:
        c->pstate = EPK_P_IDLE;
        return;
    }
}

/* Comma-separated decimal fields after the command (serial.md §3): ",[sp][+-]digits[sp]".
 * Fills v[0..n-1] with the fields that parse, stops at the first missing or malformed one
 * and returns how many parsed. Values saturate to -1000000..1000000. */
uint8_t epk_parse_args(const char *s, int32_t *v, uint8_t n)
{
    uint8_t i;
    for (i = 0; i < n; i++) {
        int32_t x = 0;
        uint8_t neg = 0, digits = 0;
        if (*s != ',')
            break;
        s++;
        while (*s == ' ')
            s++;
        if (*s == '+' || *s == '-')
            neg = (uint8_t)(*s++ == '-');
        while (*s >= '0' && *s <= '9') {
            if (x < 1000000L)
                x = x * 10 + (*s - '0');
            digits++;
            s++;
        }
        while (*s == ' ')
            s++;
        if (!digits || (*s != ',' && *s != 0))
            break;
        if (x > 1000000L)
            x = 1000000L;
        v[i] = neg ? -x : x;
    }
    return i;
}
