/* cpwalk: the footstep-plan parser of the native FMUs (see cpw_footsteps.h).
 *
 * A schema-directed recursive-descent parser without recursion: the document is an object
 * (level 1) whose "start" is an object of two arrays and whose "steps" is an array of
 * objects (levels 2-3); anything else is an error at the first byte that does not fit, so
 * the nesting depth is bounded by the schema (3) and every loop advances the position.
 *
 * Two passes over the text: the first validates everything and collects the top-level
 * values (start feet, double-support durations, counts), the second writes the rows (the
 * start stance and the initial duration are needed before the first step, and JSON keys
 * come in any order).
 *
 * Numbers: the JSON grammar is checked here; the token (at most CPW_FS_MAX_NUMBER_LENGTH
 * characters) is copied with '.' replaced by the locale's decimal point and converted with
 * strtod, which is correctly rounded (IEEE round to nearest even) like Python's float(), so
 * the result is the same double whatever LC_NUMERIC is.
 */
#include "cpw_footsteps.h"

#include <locale.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cpw_footsteps_limits.h"

#define KEY_CAP 32 /* longer keys are no keys of the format (buffers of KEY_CAP + 1) */

typedef struct {
    const unsigned char *s;
    size_t n, i;
    char *err;
    size_t err_len;
    const cpw_footstep_defaults *d;
    /* pass 2 output (NULL in pass 1) */
    double *rec;
    int rows;
    double feet[6]; /* left x, y, yaw, right x, y, yaw */
    /* collected in pass 1 */
    int have_ids, have_fds, have_start;
    double ids, fds, start[6];
    long n_steps, n_rows;
    int last_side; /* -1 none, 0 left, 1 right */
} parser;

static int fail(parser *p, const char *fmt, ...) {
    char msg[256];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (p->err && p->err_len > 0) snprintf(p->err, p->err_len, "%s (at byte %lu)", msg,
                                           (unsigned long)p->i);
    return 1;
}

static void ws(parser *p) {
    while (p->i < p->n) {
        unsigned char c = p->s[p->i];
        if (c != ' ' && c != '\t' && c != '\n' && c != '\r') break;
        p->i++;
    }
}

static int peek(parser *p) { return p->i < p->n ? p->s[p->i] : -1; }

static int expect(parser *p, char c, const char *where) {
    ws(p);
    if (peek(p) != (unsigned char)c) {
        if (p->i >= p->n) return fail(p, "unexpected end of the plan: expected '%c' %s", c,
                                      where);
        return fail(p, "expected '%c' %s", c, where);
    }
    p->i++;
    return 0;
}

static int hexval(int c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

/* Length of the valid UTF-8 sequence at s[i] (lead byte >= 0x80), 0 if invalid. */
static size_t utf8_len(const unsigned char *s, size_t n, size_t i) {
    unsigned char c = s[i];
    size_t len, k;
    unsigned char lo = 0x80, hi = 0xBF;
    if (c >= 0xC2 && c <= 0xDF) len = 2;
    else if (c >= 0xE0 && c <= 0xEF) {
        len = 3;
        if (c == 0xE0) lo = 0xA0;
        if (c == 0xED) hi = 0x9F; /* no UTF-16 surrogates */
    } else if (c >= 0xF0 && c <= 0xF4) {
        len = 4;
        if (c == 0xF0) lo = 0x90;
        if (c == 0xF4) hi = 0x8F; /* <= U+10FFFF */
    } else return 0;
    if (i + len > n) return 0;
    for (k = 1; k < len; ++k) {
        unsigned char b = s[i + k];
        if (k == 1 ? (b < lo || b > hi) : (b < 0x80 || b > 0xBF)) return 0;
    }
    return len;
}

/* A string at s[i] == '"'. Its decoded text goes to out (ASCII code points as bytes, any
 * other character as the byte 0xFF, which no key of the format contains), *len its length
 * (capped at cap: a longer string is no key). */
static int string(parser *p, char *out, size_t cap, size_t *len) {
    size_t m = 0;
    p->i++; /* the opening quote */
    for (;;) {
        unsigned char c;
        int code = -1;
        if (p->i >= p->n) return fail(p, "unterminated string");
        c = p->s[p->i];
        if (c == '"') {
            p->i++;
            break;
        }
        if (c < 0x20) return fail(p, "control character in a string");
        if (c == '\\') {
            int e;
            p->i++;
            if (p->i >= p->n) return fail(p, "unterminated string");
            e = p->s[p->i];
            switch (e) {
            case '"': case '\\': case '/': code = e; break;
            case 'b': code = '\b'; break;
            case 'f': code = '\f'; break;
            case 'n': code = '\n'; break;
            case 'r': code = '\r'; break;
            case 't': code = '\t'; break;
            case 'u': {
                int k, v = 0;
                if (p->n - p->i < 5) return fail(p, "invalid \\u escape");
                for (k = 1; k <= 4; ++k) {
                    int h = hexval(p->s[p->i + k]);
                    if (h < 0) return fail(p, "invalid \\u escape");
                    v = v * 16 + h;
                }
                p->i += 4;
                code = v < 0x80 ? v : 0x100;
                break;
            }
            default: return fail(p, "invalid escape in a string");
            }
            p->i++;
        } else if (c >= 0x80) {
            size_t k = utf8_len(p->s, p->n, p->i);
            if (k == 0) return fail(p, "invalid UTF-8 in a string");
            p->i += k;
            code = 0x100;
        } else {
            code = c;
            p->i++;
        }
        if (m < cap) out[m] = code < 0x80 ? (char)code : (char)0xFF;
        m++;
    }
    *len = m < cap ? m : cap + 1;
    return 0;
}

/* The key for a message: itself if short printable ASCII, else "<key>". */
static const char *shown(char *k, size_t len) {
    size_t j;
    if (len >= KEY_CAP) return "<key>";
    for (j = 0; j < len; ++j)
        if (k[j] < 0x20 || k[j] > 0x7E) return "<key>";
    k[len] = '\0';
    return k;
}

static int is_key(const char *k, size_t len, const char *name) {
    return len == strlen(name) && memcmp(k, name, len) == 0;
}

/* A key and its colon; the decoded key in k (KEY_CAP bytes), *len its length. */
static int key(parser *p, char *k, size_t *len, const char *where) {
    ws(p);
    if (peek(p) != '"') {
        if (p->i >= p->n) return fail(p, "unexpected end of the plan: expected a key %s",
                                      where);
        return fail(p, "expected a key (a string) %s", where);
    }
    if (string(p, k, KEY_CAP, len)) return 1;
    return expect(p, ':', "after a key");
}

/* After a member or element: 1 in *more if a ',' follows, 0 if the closing bracket. */
static int next(parser *p, char close, int *more, const char *where) {
    ws(p);
    if (peek(p) == ',') {
        p->i++;
        *more = 1;
        return 0;
    }
    if (peek(p) == (unsigned char)close) {
        p->i++;
        *more = 0;
        return 0;
    }
    if (p->i >= p->n) return fail(p, "unexpected end of the plan in %s", where);
    return fail(p, "expected ',' or '%c' in %s", close, where);
}

static const cpw_fs_limit *limit_of(const char *key) {
    int j;
    for (j = 0; j < CPW_FS_N_LIMITS; ++j)
        if (strcmp(CPW_FS_LIMITS[j].key, key) == 0) return &CPW_FS_LIMITS[j];
    return NULL;
}

static int is_digit(int c) { return c >= '0' && c <= '9'; }

/* A JSON number, converted as Python's float(); `name` for messages, `limit` its key. */
static int number(parser *p, double *out, const char *name, const char *limit) {
    size_t start, len, k, j = 0;
    char buf[CPW_FS_MAX_NUMBER_LENGTH + 16], *end;
    const char *point;
    size_t point_len;
    const cpw_fs_limit *lim = limit_of(limit);
    double x;
    ws(p);
    start = p->i;
    if (peek(p) == '-') p->i++;
    if (peek(p) == '0') p->i++;
    else if (peek(p) >= '1' && peek(p) <= '9') {
        while (is_digit(peek(p))) p->i++;
    } else {
        p->i = start;
        return fail(p, "`%s` must be a number", name);
    }
    if (peek(p) == '.') {
        p->i++;
        if (!is_digit(peek(p))) return fail(p, "`%s`: invalid number (digit expected)", name);
        while (is_digit(peek(p))) p->i++;
    }
    if (peek(p) == 'e' || peek(p) == 'E') {
        p->i++;
        if (peek(p) == '+' || peek(p) == '-') p->i++;
        if (!is_digit(peek(p))) return fail(p, "`%s`: invalid number (exponent digit "
                                            "expected)", name);
        while (is_digit(peek(p))) p->i++;
    }
    len = p->i - start;
    if (len > CPW_FS_MAX_NUMBER_LENGTH) return fail(p, "`%s`: a number of at most %d "
                                                   "characters expected, got %lu", name,
                                                   CPW_FS_MAX_NUMBER_LENGTH,
                                                   (unsigned long)len);
    /* the locale's decimal point instead of '.' (strtod reads the C locale's otherwise) */
    point = localeconv()->decimal_point;
    if (point == NULL || point[0] == '\0') point = ".";
    point_len = strlen(point);
    if (point_len > 8) return fail(p, "`%s`: unsupported locale decimal point", name);
    for (k = 0; k < len; ++k) {
        char c = (char)p->s[start + k];
        if (c == '.') {
            memcpy(buf + j, point, point_len);
            j += point_len;
        } else buf[j++] = c;
    }
    buf[j] = '\0';
    x = strtod(buf, &end);
    if (end != buf + j) return fail(p, "`%s`: number conversion failed", name);
    if (!isfinite(x)) return fail(p, "`%s` must be a finite number, got %.*s", name,
                                  (int)len, (const char *)p->s + start);
    if (lim != NULL) {
        int ok_lo = lim->low_inclusive ? x >= lim->low : x > lim->low;
        int ok_hi = lim->high_inclusive ? x <= lim->high : x < lim->high;
        if (!(ok_lo && ok_hi)) return fail(p, "`%s` must be %s, got %.17g", name,
                                           lim->allowed, x);
    }
    *out = x;
    return 0;
}

/* start.left / start.right: [x, y, yaw]. */
static int pose(parser *p, double *out, const char *name) {
    static const char *const keys[3] = {"x", "y", "yaw"};
    char item[48];
    int k, more;
    if (expect(p, '[', name)) return 1;
    for (k = 0; k < 3; ++k) {
        snprintf(item, sizeof item, "%s[%d]", name, k);
        if (number(p, &out[k], item, keys[k])) return 1;
        if (next(p, ']', &more, name)) return 1;
        if (more != (k < 2)) return fail(p, "`%s` must be a list [x, y, yaw] of 3 numbers",
                                         name);
    }
    return 0;
}

static int start(parser *p) {
    char k[KEY_CAP + 1];
    size_t len;
    int more = 1, seen[2] = {0, 0};
    double feet[6];
    if (expect(p, '{', "for `start`")) return 1;
    ws(p);
    if (peek(p) == '}') {
        p->i++;
        more = 0;
    }
    while (more) {
        int side;
        if (key(p, k, &len, "in `start`")) return 1;
        if (is_key(k, len, "left")) side = 0;
        else if (is_key(k, len, "right")) side = 1;
        else return fail(p, "`start.%s` must be 'left' or 'right' (unknown key)",
                         shown(k, len));
        if (seen[side]) return fail(p, "duplicate key `start.%s`", side ? "right" : "left");
        seen[side] = 1;
        if (pose(p, feet + 3 * side, side ? "start.right" : "start.left")) return 1;
        if (next(p, '}', &more, "`start`")) return 1;
    }
    if (!seen[0] || !seen[1]) return fail(p, "`start.%s` is missing", seen[0] ? "right" :
                                          "left");
    memcpy(p->start, feet, sizeof feet);
    p->have_start = 1;
    return 0;
}

static void emit(parser *p, double support, double duration, double lift, double final) {
    double *r = p->rec + (size_t)p->rows * CPW_FS_RECORD_FIELDS;
    r[0] = support;
    r[1] = duration;
    memcpy(r + 2, p->feet, sizeof p->feet);
    r[8] = lift;
    r[9] = final;
    p->rows++;
}

enum { K_SIDE, K_X, K_Y, K_YAW, K_STEP_TIME, K_SWING_HEIGHT, K_DS_TIME, K_N };
static const char *const STEP_KEYS[K_N] = {"side", "x", "y", "yaw", "step_time",
                                           "swing_height", "ds_time"};

static int step(parser *p, long index) {
    char k[KEY_CAP + 1], v[KEY_CAP + 1], name[64];
    size_t len, vlen;
    int more = 1, seen[K_N] = {0}, side = -1, j;
    double val[K_N] = {0};
    ws(p);
    if (peek(p) != '{') return fail(p, "`steps[%ld]` must be an object (a step)", index);
    p->i++;
    ws(p);
    if (peek(p) == '}') {
        p->i++;
        more = 0;
    }
    while (more) {
        if (key(p, k, &len, "in a step")) return 1;
        for (j = 0; j < K_N; ++j)
            if (is_key(k, len, STEP_KEYS[j])) break;
        if (j == K_N) return fail(p, "`steps[%ld].%s` must be a key of a step (side, x, y, "
                                  "yaw, step_time, swing_height, ds_time)", index,
                                  shown(k, len));
        if (seen[j]) return fail(p, "duplicate key `steps[%ld].%s`", index, STEP_KEYS[j]);
        seen[j] = 1;
        snprintf(name, sizeof name, "steps[%ld].%s", index, STEP_KEYS[j]);
        if (j == K_SIDE) {
            ws(p);
            if (peek(p) != '"') return fail(p, "`%s` must be 'left' or 'right'", name);
            if (string(p, v, KEY_CAP, &vlen)) return 1;
            if (is_key(v, vlen, "left")) side = 0;
            else if (is_key(v, vlen, "right")) side = 1;
            else return fail(p, "`%s` must be 'left' or 'right'", name);
        } else if (number(p, &val[j], name, STEP_KEYS[j])) return 1;
        if (next(p, '}', &more, "a step")) return 1;
    }
    for (j = 0; j < K_STEP_TIME; ++j)
        if (!seen[j]) return fail(p, "`steps[%ld].%s` is missing", index, STEP_KEYS[j]);
    if (p->last_side == side)
        return fail(p, "`steps[%ld].side` must be '%s' (steps alternate feet; steps[%ld] "
                    "swings the %s foot too)", index, side ? "left" : "right", index - 1,
                    side ? "right" : "left");
    p->last_side = side;
    if (p->rec != NULL) {
        if (seen[K_DS_TIME] && val[K_DS_TIME] > 0.0)
            emit(p, 0.0, val[K_DS_TIME], p->d->swing_height, 0.0);
        p->feet[3 * side] = val[K_X];
        p->feet[3 * side + 1] = val[K_Y];
        p->feet[3 * side + 2] = val[K_YAW];
        emit(p, side ? 1.0 : 2.0, seen[K_STEP_TIME] ? val[K_STEP_TIME] : p->d->step_time,
             seen[K_SWING_HEIGHT] ? val[K_SWING_HEIGHT] : p->d->swing_height, 0.0);
    }
    p->n_rows += 1 + (seen[K_DS_TIME] && val[K_DS_TIME] > 0.0);
    return 0;
}

static int steps(parser *p) {
    int more = 1;
    if (expect(p, '[', "for `steps` (a list of steps)")) return 1;
    ws(p);
    if (peek(p) == ']') {
        p->i++;
        more = 0;
    }
    while (more) {
        if (p->n_steps >= CPW_FS_MAX_STEPS)
            return fail(p, "`steps` must be at most %d steps", CPW_FS_MAX_STEPS);
        if (step(p, p->n_steps)) return 1;
        p->n_steps++;
        if (next(p, ']', &more, "`steps`")) return 1;
    }
    return 0;
}

enum { T_IDS, T_FDS, T_START, T_STEPS, T_N };
static const char *const TOP_KEYS[T_N] = {"initial_ds_time", "final_ds_time", "start",
                                          "steps"};

/* One pass over the document. */
static int document(parser *p) {
    char k[KEY_CAP + 1];
    size_t len;
    int more = 1, seen[T_N] = {0}, j;
    p->i = 0;
    p->n_steps = 0;
    p->n_rows = 2;
    p->last_side = -1;
    if (expect(p, '{', "at the start of the plan (an object)")) return 1;
    ws(p);
    if (peek(p) == '}') {
        p->i++;
        more = 0;
    }
    while (more) {
        if (key(p, k, &len, "in the plan")) return 1;
        for (j = 0; j < T_N; ++j)
            if (is_key(k, len, TOP_KEYS[j])) break;
        if (j == T_N) return fail(p, "`%s` must be a key of a footstep plan "
                                  "(initial_ds_time, final_ds_time, start, steps)",
                                  shown(k, len));
        if (seen[j]) return fail(p, "duplicate key `%s`", TOP_KEYS[j]);
        seen[j] = 1;
        if (j == T_IDS) {
            if (number(p, &p->ids, "initial_ds_time", "initial_ds_time")) return 1;
            p->have_ids = 1;
        } else if (j == T_FDS) {
            if (number(p, &p->fds, "final_ds_time", "final_ds_time")) return 1;
            p->have_fds = 1;
        } else if (j == T_START) {
            if (start(p)) return 1;
        } else if (steps(p)) return 1;
        if (next(p, '}', &more, "the plan")) return 1;
    }
    ws(p);
    if (p->i != p->n) return fail(p, "extra data after the plan");
    if (!seen[T_STEPS]) return fail(p, "`steps` is missing");
    return 0;
}

int cpw_footsteps_parse(const char *text, const cpw_footstep_defaults *d, double *records,
                        int max_rows, int *n_rows, char *err, size_t err_len) {
    parser p;
    size_t n = 0;
    memset(&p, 0, sizeof p);
    p.err = err;
    p.err_len = err_len;
    if (err && err_len) err[0] = '\0';
    if (text == NULL || d == NULL || n_rows == NULL) return fail(&p, "no plan text, "
                                                                 "defaults or n_rows");
    while (n <= (size_t)CPW_FS_MAX_TEXT_BYTES && text[n] != '\0') n++;
    if (n > (size_t)CPW_FS_MAX_TEXT_BYTES)
        return fail(&p, "`footsteps` must be at most %d bytes", CPW_FS_MAX_TEXT_BYTES);
    p.s = (const unsigned char *)text;
    p.n = n;
    p.d = d;
    if (document(&p)) return 1; /* pass 1: validate, collect */
    if (records == NULL) {
        *n_rows = (int)p.n_rows;
        return 0;
    }
    if (p.n_rows > max_rows) {
        p.i = 0;
        return fail(&p, "the plan has %ld phases, more than max_rows = %d", p.n_rows,
                    max_rows);
    }
    /* pass 2: the rows */
    if (p.have_start) memcpy(p.feet, p.start, sizeof p.feet);
    else {
        double half = 0.5 * d->step_width;
        double feet[6] = {0.0, half, 0.0, 0.0, -half, 0.0};
        memcpy(p.feet, feet, sizeof feet);
    }
    p.rec = records;
    p.rows = 0;
    emit(&p, 0.0, p.have_ids ? p.ids : d->initial_ds_time, d->swing_height, 0.0);
    if (document(&p)) return 1;
    emit(&p, 0.0, p.have_fds ? p.fds : d->final_ds_time, d->swing_height, 1.0);
    *n_rows = p.rows;
    return 0;
}
