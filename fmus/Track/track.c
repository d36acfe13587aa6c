/* Track: the irregularities the car's four wheelsets meet as it runs at constant speed (docs/track.md, "The track
 * as a unit"), from the track in resources/track.csv.
 *
 * Wheelset k is at s_k(t) = start + speed t - wheelset[k].offset along the track. Each quantity q (vertical,
 * alignment, cross level, gauge) is the cubic spline through the file's samples with not-a-knot end conditions
 * (scipy.interpolate.CubicSpline's default: a parabola through three samples, a line through two), at s_k clipped to
 * the track's ends, faded in over the first `ramp` seconds:
 *   q_k = f(t) q(s_k),   dq_k/dt = f(t) speed q'(s_k) + f'(t) q(s_k),   f = x^2 (3 - 2x), x = min(t/ramp, 1),
 * so that a run starts from rest (ramp = 0: f = 1). A wheelset more than 1e-9 max(1, |s_end|) m off the track is
 * an error, never extrapolated track. No states: the outputs are functions of time.
 *
 * The spline is computed as scipy 1.17 computes it (the same system for the slopes, solved the way LAPACK's dgtsv
 * solves it, and the same polynomial evaluation as scipy's PPoly), so that the unit gives what
 * railcosim.vehicle.car.track_signals gives for the same track: tests/test_track_unit.py. */
#include <errno.h>
#include <locale.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "unit.h"

#define QUANTITIES 4
#define WHEELSETS 4
#define RESOURCE "track.csv"
#define MAX_FILE_BYTES (1L << 30)

static const char *const COLUMN[1 + QUANTITIES] = {"s_m", "vertical_m", "alignment_m", "cross_level_m", "gauge_m"};
static const char HEADER[] = "s_m,vertical_m,alignment_m,cross_level_m,gauge_m";

#define WHEELSET_OUTPUTS(k)                                                                                     \
    {R_wheelset_##k##_vertical, R_wheelset_##k##_alignment, R_wheelset_##k##_crossLevel, R_wheelset_##k##_gauge, \
     R_wheelset_##k##_verticalRate, R_wheelset_##k##_alignmentRate, R_wheelset_##k##_crossLevelRate,             \
     R_wheelset_##k##_gaugeRate}
static const int OUTPUT[WHEELSETS][2 * QUANTITIES] = {WHEELSET_OUTPUTS(1), WHEELSET_OUTPUTS(2), WHEELSET_OUTPUTS(3),
                                                      WHEELSET_OUTPUTS(4)};
static const int OFFSET[WHEELSETS] = {R_wheelset_1_offset, R_wheelset_2_offset, R_wheelset_3_offset,
                                      R_wheelset_4_offset};

/* inst->data: the track, read-only once read */
typedef struct {
    char *file;               /* its path, for messages */
    size_t n;                 /* samples */
    double *s;                /* distance along the track, m, strictly increasing */
    double *y[QUANTITIES];    /* vertical, alignment, cross level, gauge at s, m */
    double *dy[QUANTITIES];   /* the splines' slopes at s, m/m */
} Track;

static void *allocate(Instance *inst, size_t count, size_t size) {
    void *p = inst->callbacks.allocateMemory(count, size);
    if (!p) unit_error(inst, "fmi2Instantiate: out of memory for the track (%zu x %zu bytes).", count, size);
    return p;
}

/* ------------------------------------------------------------------------------------------------- the spline */

/* Solve the tridiagonal system (dl below, d on, du above the diagonal; n equations) for b in place, as LAPACK's
 * dgtsv does for one right-hand side: Gaussian elimination with partial pivoting, dl holding the fill-in. 0 if it
 * is singular. */
static int solve_tridiagonal(size_t n, double *dl, double *d, double *du, double *b) {
    for (size_t i = 0; i + 1 < n; i++) {
        if (fabs(d[i]) >= fabs(dl[i])) { /* no row interchange */
            if (d[i] == 0.0) return 0;
            double fact = dl[i] / d[i];
            d[i + 1] = d[i + 1] - fact * du[i];
            b[i + 1] = b[i + 1] - fact * b[i];
            dl[i] = 0.0;
        } else { /* interchange rows i and i + 1 */
            double fact = d[i] / dl[i];
            d[i] = dl[i];
            double temp = d[i + 1];
            d[i + 1] = du[i] - fact * temp;
            if (i + 2 < n) {
                dl[i] = du[i + 1];
                du[i + 1] = -fact * dl[i];
            }
            du[i] = temp;
            temp = b[i];
            b[i] = b[i + 1];
            b[i + 1] = temp - fact * b[i + 1];
        }
    }
    if (d[n - 1] == 0.0) return 0;
    b[n - 1] = b[n - 1] / d[n - 1];
    if (n > 1) b[n - 2] = (b[n - 2] - du[n - 2] * b[n - 1]) / d[n - 2];
    for (size_t i = n - 2; i-- > 0;) b[i] = (b[i] - du[i] * b[i + 1] - dl[i] * b[i + 2]) / d[i];
    return 1;
}

/* The slopes dy at x of the not-a-knot cubic spline through (x, y), n >= 2, as scipy's CubicSpline sets up their
 * system; dl, d, du: n doubles of scratch each. 0 if the system is singular. */
static int spline_slopes(size_t n, const double *x, const double *y, double *dy, double *dl, double *d, double *du) {
#define DX(i) (x[(i) + 1] - x[i])
#define SLOPE(i) ((y[(i) + 1] - y[i]) / DX(i))
    if (n == 2) { /* a line */
        dy[0] = dy[1] = SLOPE(0);
        return 1;
    }
    if (n == 3) { /* the parabola through the three samples */
        d[0] = 1.0, du[0] = 1.0;
        dl[0] = DX(1), d[1] = 2.0 * (DX(0) + DX(1)), du[1] = DX(0);
        dl[1] = 1.0, d[2] = 1.0;
        dy[0] = 2.0 * SLOPE(0);
        dy[1] = 3.0 * (DX(0) * SLOPE(1) + DX(1) * SLOPE(0));
        dy[2] = 2.0 * SLOPE(1);
        return solve_tridiagonal(n, dl, d, du, dy);
    }
    for (size_t i = 1; i + 1 < n; i++) { /* continuity of the second derivative at x[i] */
        dl[i - 1] = DX(i);
        d[i] = 2.0 * (DX(i - 1) + DX(i));
        du[i] = DX(i - 1);
        dy[i] = 3.0 * (DX(i) * SLOPE(i - 1) + DX(i - 1) * SLOPE(i));
    }
    /* not-a-knot: the third derivative is continuous at x[1] and at x[n-2] */
    double w = x[2] - x[0];
    d[0] = DX(1);
    du[0] = w;
    dy[0] = ((DX(0) + 2.0 * w) * DX(1) * SLOPE(0) + DX(0) * DX(0) * SLOPE(1)) / w;
    w = x[n - 1] - x[n - 3];
    d[n - 1] = DX(n - 3);
    dl[n - 2] = w;
    dy[n - 1] = (DX(n - 2) * DX(n - 2) * SLOPE(n - 3) + (2.0 * w + DX(n - 2)) * DX(n - 3) * SLOPE(n - 2)) / w;
    return solve_tridiagonal(n, dl, d, du, dy);
#undef DX
#undef SLOPE
}

/* The interval i of x in [s[0], s[n-1]]: s[i] <= x < s[i+1], the last one for x = s[n-1]. */
static size_t interval(const Track *track, double x) {
    size_t low = 0, high = track->n - 1;
    if (x >= track->s[high]) return high - 1;
    while (high - low > 1) {
        size_t mid = low + (high - low) / 2;
        if (x < track->s[mid]) high = mid;
        else low = mid;
    }
    return low;
}

/* Value and slope of quantity q's spline at x in interval i: the Hermite cubic of the interval, its coefficients
 * and their evaluation written as scipy's CubicHermiteSpline and PPoly write them. */
static void spline_at(const Track *track, int q, size_t i, double x, double *value, double *slope) {
    const double *s = track->s, *y = track->y[q], *dy = track->dy[q];
    double h = s[i + 1] - s[i], m = (y[i + 1] - y[i]) / h, t = (dy[i] + dy[i + 1] - 2.0 * m) / h;
    double c0 = t / h, c1 = (m - dy[i]) / h - t, c2 = dy[i], c3 = y[i];
    double z = x - s[i], z2 = z * z;
    *value = c3 + c2 * z + c1 * z2 + c0 * (z2 * z);
    *slope = c2 + c1 * z * 2.0 + c0 * z2 * 3.0;
}

/* ----------------------------------------------------------------------------------------- resources/track.csv */

static int blank(char c) { return c == ' ' || c == '\t' || c == '\v' || c == '\f' || c == '\r'; }

/* [*begin, *end) without the blanks around it */
static void strip(const char **begin, const char **end) {
    while (*begin < *end && blank(**begin)) (*begin)++;
    while (*end > *begin && blank((*end)[-1])) (*end)--;
}

/* The decimal number that is exactly [begin, end), as Python's float() reads it (strtod, which rounds correctly,
 * whatever the locale's decimal point); 0 if it is none. Hexadecimal and the words inf and nan are refused. */
static int parse_number(const char *begin, const char *end, char point, double *out) {
    char text[80];
    size_t len = (size_t)(end - begin);
    if (len == 0 || len >= sizeof text) return 0;
    for (size_t k = 0; k < len; k++) {
        char c = begin[k];
        if (!((c >= '0' && c <= '9') || c == '+' || c == '-' || c == '.' || c == 'e' || c == 'E')) return 0;
        text[k] = c == '.' ? point : c;
    }
    text[len] = '\0';
    char *stop = NULL;
    *out = strtod(text, &stop);
    return stop == text + len;
}

/* The whole file, NUL-terminated, into *text (allocated); 0 after logging why not. */
static int read_file(Instance *inst, const char *path, char **text, size_t *size) {
    FILE *f = fopen(path, "rb");
    if (!f) {
        unit_error(inst, "%s: cannot be opened (%s): the Track unit reads its track from resources/" RESOURCE " in its "
                         "FMU.", path, errno == ENOENT ? "no such file" : "not readable");
        return 0;
    }
    long length = fseek(f, 0, SEEK_END) == 0 ? ftell(f) : -1;
    if (length < 0 || length > MAX_FILE_BYTES || fseek(f, 0, SEEK_SET) != 0) {
        unit_error(inst, "%s: cannot be read (%s).", path,
                   length > MAX_FILE_BYTES ? "larger than 1 GiB" : "not a regular file");
        fclose(f);
        return 0;
    }
    *text = (char *)allocate(inst, (size_t)length + 1, 1);
    if (!*text) {
        fclose(f);
        return 0;
    }
    size_t got = fread(*text, 1, (size_t)length, f);
    int failed = ferror(f) || got != (size_t)length;
    fclose(f);
    if (failed) {
        unit_error(inst, "%s: cannot be read (a folder, or a read error after %zu of %ld bytes).", path, got, length);
        return 0;
    }
    (*text)[length] = '\0';
    if (memchr(*text, '\0', (size_t)length)) {
        unit_error(inst, "%s: is not a text file (it holds a NUL byte).", path);
        return 0;
    }
    *size = (size_t)length;
    return 1;
}

/* The comma-separated fields of [begin, end), each without the blanks around it, into fb/fe (the first max of
 * them); returns how many there are. */
static int split(const char *begin, const char *end, const char **fb, const char **fe, int max) {
    int count = 0;
    for (const char *f = begin;;) {
        const char *e = f;
        while (e < end && *e != ',') e++;
        if (count < max) {
            fb[count] = f, fe[count] = e;
            strip(&fb[count], &fe[count]);
        }
        count++;
        if (e == end) return count;
        f = e + 1;
    }
}

#define FIELDS (1 + QUANTITIES)
#define SHOWN(b, e) (int)((e) - (b) > 60 ? 60 : (e) - (b)), (b) /* at most 60 characters of [b, e) for "%.*s" */

/* The samples of the file's text into track (its arrays allocated for at least as many rows as the text has
 * lines); 0 after logging the file, the line and what was expected. */
static int parse_track(Instance *inst, Track *track, const char *text, size_t size) {
    const char point = localeconv()->decimal_point[0];
    const char *p = text, *stop = text + size;
    long header = 0, previous = 0; /* the lines of the header and of the last row */
    for (long line = 1; p < stop; line++) {
        const char *begin = p, *end = p;
        while (end < stop && *end != '\n' && *end != '\r') end++;
        p = end + (end + 1 < stop && end[0] == '\r' && end[1] == '\n' ? 2 : 1);
        strip(&begin, &end);
        if (begin == end || *begin == '#') continue; /* blank lines and comments, anywhere */
        const char *fb[FIELDS], *fe[FIELDS];
        int count = split(begin, end, fb, fe, FIELDS);
        if (!header) {
            int ok = count == FIELDS;
            for (int c = 0; ok && c < FIELDS; c++)
                ok = (size_t)(fe[c] - fb[c]) == strlen(COLUMN[c]) && strncmp(fb[c], COLUMN[c], strlen(COLUMN[c])) == 0;
            if (!ok) {
                unit_error(inst, "%s:%ld: expected the header %s (as railcosim.vehicle.track.write_track_csv(track, "
                                 "path, unit=\"m\") writes it), got '%.*s'.", track->file, line, HEADER,
                           SHOWN(begin, end));
                return 0;
            }
            header = line;
            continue;
        }
        if (count != FIELDS) {
            unit_error(inst, "%s:%ld: expected %d comma-separated values (%s), got %d.", track->file, line, FIELDS,
                       "s_m, vertical_m, alignment_m, cross_level_m, gauge_m", count);
            return 0;
        }
        double v[FIELDS];
        for (int c = 0; c < FIELDS; c++) {
            if (!parse_number(fb[c], fe[c], point, &v[c])) {
                unit_error(inst, "%s:%ld: column '%s': '%.*s' is not a number.", track->file, line, COLUMN[c],
                           SHOWN(fb[c], fe[c]));
                return 0;
            }
            if (!isfinite(v[c])) {
                unit_error(inst, "%s:%ld: column '%s': value is %.*s (NaN or infinite).", track->file, line,
                           COLUMN[c], SHOWN(fb[c], fe[c]));
                return 0;
            }
        }
        size_t k = track->n;
        if (k > 0 && !(v[0] > track->s[k - 1])) {
            unit_error(inst, "%s:%ld: distance %.6g m does not increase (previous row, line %ld, is at %.6g m).",
                       track->file, line, v[0], previous, track->s[k - 1]);
            return 0;
        }
        track->s[k] = v[0];
        for (int q = 0; q < QUANTITIES; q++) track->y[q][k] = v[1 + q];
        track->n = k + 1;
        previous = line;
    }
    if (!header) {
        unit_error(inst, "%s: no header line (the file is empty or only comments); expected %s.", track->file, HEADER);
        return 0;
    }
    if (track->n < 2) {
        unit_error(inst, "%s:%ld: track is too short: %zu data row(s); need at least 2.", track->file,
                   previous ? previous : header, track->n);
        return 0;
    }
    return 1;
}

fmi2Status unit_instantiate(Instance *inst, const char *resources) {
    Track *track = (Track *)allocate(inst, 1, sizeof(Track));
    if (!track) return fmi2Error;
    inst->data = track;
    size_t length = strlen(resources) + sizeof RESOURCE;
    track->file = (char *)allocate(inst, length, 1);
    if (!track->file) return fmi2Error;
    snprintf(track->file, length, "%s%s", resources, RESOURCE);

    char *text = NULL;
    size_t size = 0;
    if (!read_file(inst, track->file, &text, &size)) {
        inst->callbacks.freeMemory(text);
        return fmi2Error;
    }
    size_t rows = 1;
    for (size_t k = 0; k < size; k++) rows += text[k] == '\n' || text[k] == '\r';
    /* s, y and dy of every quantity in one block, and the solver's scratch */
    double *block = (double *)allocate(inst, (1 + 2 * QUANTITIES) * rows, sizeof(double));
    double *scratch = block ? (double *)allocate(inst, 3 * rows, sizeof(double)) : NULL;
    int ok = block && scratch;
    if (block) {
        track->s = block;
        for (int q = 0; q < QUANTITIES; q++) {
            track->y[q] = block + (1 + q) * rows;
            track->dy[q] = block + (1 + QUANTITIES + q) * rows;
        }
    }
    ok = ok && parse_track(inst, track, text, size);
    for (int q = 0; ok && q < QUANTITIES; q++) {
        if (!spline_slopes(track->n, track->s, track->y[q], track->dy[q], scratch, scratch + rows,
                           scratch + 2 * rows)) {
            unit_error(inst, "%s: the spline of column '%s' has a singular system (distances too close for double "
                             "precision?).", track->file, COLUMN[1 + q]);
            ok = 0;
        }
    }
    inst->callbacks.freeMemory(scratch);
    inst->callbacks.freeMemory(text);
    return ok ? fmi2OK : fmi2Error;
}

void unit_free_instance(Instance *inst) {
    Track *track = (Track *)inst->data;
    if (!track) return;
    inst->callbacks.freeMemory(track->s);
    inst->callbacks.freeMemory(track->file);
    inst->callbacks.freeMemory(track);
    inst->data = NULL;
}

/* --------------------------------------------------------------------------------------------------- physics */

fmi2Status unit_calculate_parameters(Instance *inst) {
    REQUIRE_ALL(inst, unit_require_nonnegative, {R_speed, R_ramp});
    REQUIRE_ALL(inst, unit_require_finite, {R_start, R_wheelset_1_offset, R_wheelset_2_offset, R_wheelset_3_offset,
                R_wheelset_4_offset});
    const Track *track = (const Track *)inst->data;
    RV(track_begin) = track->s[0];
    RV(track_end) = track->s[track->n - 1];
    return fmi2OK;
}

void unit_initialize_states(Instance *inst) { (void)inst; }

void unit_derivatives(Instance *inst) { (void)inst; }

void unit_outputs(Instance *inst) {
    const Track *track = (const Track *)inst->data;
    const double first = track->s[0], last = track->s[track->n - 1];
    const double tolerance = 1e-9 * fmax(1.0, fabs(last));
    double t = inst->s.time, ramp = RV(ramp), fade = 1.0, dfade = 0.0;
    if (ramp > 0.0) {
        double x = fmin(fmax(t / ramp, 0.0), 1.0);
        fade = x * x * (3.0 - 2.0 * x); /* smoothstep: the value and its slope start at zero */
        dfade = t > 0.0 && t < ramp ? 6.0 * (t / ramp) * (1.0 - t / ramp) / ramp : 0.0;
    }
    for (int k = 0; k < WHEELSETS; k++) {
        double s = RV(start) + RV(speed) * t - inst->s.r[OFFSET[k]];
        if (!(s >= first - tolerance && s <= last + tolerance)) { /* the file's path is in the instantiation's log */
            if (s < first - tolerance)
                unit_fault(inst, "wheelset[%d] at s = %.9g m is before the track of resources/" RESOURCE ", %.9g .. "
                                 "%.9g m: start it further along (start - wheelset[%d].offset >= %.9g m).", k + 1, s,
                           first, last, k + 1, first);
            else if (s > last + tolerance)
                unit_fault(inst, "wheelset[%d] at s = %.9g m is past the end of the track of resources/" RESOURCE
                                 ", %.9g .. %.9g m: the run is longer than the track.", k + 1, s, first, last);
            else
                unit_fault(inst, "wheelset[%d]'s position is not a number (speed %g m/s, start %g m).", k + 1,
                           RV(speed), RV(start));
            return;
        }
        s = fmin(fmax(s, first), last);
        size_t i = interval(track, s);
        for (int q = 0; q < QUANTITIES; q++) {
            double value, slope;
            spline_at(track, q, i, s, &value, &slope);
            double rate = RV(speed) * slope;
            inst->s.r[OUTPUT[k][q]] = ramp > 0.0 ? fade * value : value;
            inst->s.r[OUTPUT[k][QUANTITIES + q]] = ramp > 0.0 ? fade * rate + dfade * value : rate;
        }
    }
}
