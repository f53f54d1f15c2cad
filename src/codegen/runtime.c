/* qfi's C runtime: the helpers that `qfi kb export-c` and `qfi gate export-c` copy into a
 * generated module, each where the module calls it. Each definition follows a marker, a comment
 * line that starts with `@` and reads `@ NAME` or `@ NAME needs DEP DEP…`, and runs to the next
 * marker; it is copied as it stands, so it comes after every helper it calls. The module's prelude defines `q_real` (double or float),
 * `Q_C(x)` for a literal, `Q_FABS`, `Q_FMIN`, … for the math functions, `Q_EPS` and `Q_COVER`.
 * A unit test compiles this file on its own, in both arithmetics. */
/*@ q_eq */
static int q_eq(q_real a, q_real b) { return a == b || Q_FABS(a - b) < Q_EPS || (isnan(a) && isnan(b)); }
/*@ q_lt needs q_eq */
static int q_lt(q_real a, q_real b) { return !q_eq(a, b) && a < b; }
/*@ q_le needs q_eq */
static int q_le(q_real a, q_real b) { return q_eq(a, b) || a < b; }
/*@ q_gt needs q_eq */
static int q_gt(q_real a, q_real b) { return !q_eq(a, b) && a > b; }
/*@ q_ge needs q_eq */
static int q_ge(q_real a, q_real b) { return q_eq(a, b) || a > b; }
/*@ q_bound */
static q_real q_bound(q_real x, q_real lo, q_real hi) { return x > hi ? hi : (x < lo ? lo : x); }
/*@ q_triangle needs q_lt q_gt q_eq */
static q_real q_triangle(q_real x, q_real a, q_real b, q_real c, q_real h) {
    if (q_lt(x, a) || q_gt(x, c)) return h * Q_C(0.0);
    if (q_eq(x, b)) return h;
    if (q_lt(x, b)) return a == -INFINITY ? h : h * (x - a) / (b - a);
    if (c == INFINITY) return h;
    return h * (c - x) / (c - b);
}
/*@ q_cover needs q_triangle */
/* The covering terms of x (supports sorted by both ends): their cell offsets and
 * memberships; -1 when more than Q_COVER cover it. */
static int q_cover(int n, const q_real *lo, const q_real *hi, const q_real (*tri)[4], const long *off, q_real x,
                   long *o, q_real *mu) {
    int first = 0, k, c = 0;
    q_real m;
    for (k = 0; k < n; k++) first += hi[k] < x;
    for (k = first; k < n; k++) {
        if (lo[k] > x) break;
        m = q_triangle(x, tri[k][0], tri[k][1], tri[k][2], tri[k][3]);
        if (m != Q_C(0.0)) {
            if (c == Q_COVER) return -1;
            o[c] = off[k];
            mu[c] = m;
            c++;
        }
    }
    return c;
}
/*@ q_trapezoid needs q_lt q_gt q_le */
static q_real q_trapezoid(q_real x, q_real a, q_real b, q_real c, q_real d, q_real h) {
    if (q_lt(x, a) || q_gt(x, d)) return h * Q_C(0.0);
    if (q_lt(x, b)) return a == -INFINITY ? h : h * Q_FMIN((x - a) / (b - a), Q_C(1.0));
    if (q_le(x, c)) return h;
    if (q_lt(x, d)) return d == INFINITY ? h : h * (d - x) / (d - c);
    if (d == INFINITY) return h;
    return h * Q_C(0.0);
}
/*@ q_rectangle needs q_ge q_le */
static q_real q_rectangle(q_real x, q_real start, q_real end, q_real h) {
    return q_ge(x, start) && q_le(x, end) ? h : h * Q_C(0.0);
}
/*@ q_gaussian */
static q_real q_gaussian(q_real x, q_real mean, q_real sd, q_real h) {
    return h * Q_EXP(-(x - mean) * (x - mean) / (Q_C(2.0) * sd * sd));
}
/*@ q_gaussian_product needs q_lt q_gt */
static q_real q_gaussian_product(q_real x, q_real mean_a, q_real sd_a, q_real mean_b, q_real sd_b, q_real h) {
    q_real a = Q_C(1.0), b = Q_C(1.0);
    if (q_lt(x, mean_a)) a = Q_EXP(-(x - mean_a) * (x - mean_a) / (Q_C(2.0) * sd_a * sd_a));
    if (q_gt(x, mean_b)) b = Q_EXP(-(x - mean_b) * (x - mean_b) / (Q_C(2.0) * sd_b * sd_b));
    return h * a * b;
}
/*@ q_bell */
static q_real q_bell(q_real x, q_real center, q_real width, q_real slope, q_real h) {
    return h * (Q_C(1.0) / (Q_C(1.0) + Q_POW(Q_FABS((x - center) / width), Q_C(2.0) * slope)));
}
/*@ q_sigmoid */
static q_real q_sigmoid(q_real x, q_real inflection, q_real slope, q_real h) {
    return h / (Q_C(1.0) + Q_EXP(-slope * (x - inflection)));
}
/*@ q_sigmoid_difference */
static q_real q_sigmoid_difference(q_real x, q_real left, q_real rising, q_real falling, q_real right, q_real h) {
    q_real a = Q_C(1.0) / (Q_C(1.0) + Q_EXP(-rising * (x - left)));
    q_real b = Q_C(1.0) / (Q_C(1.0) + Q_EXP(-falling * (x - right)));
    return h * Q_FABS(a - b);
}
/*@ q_sigmoid_product */
static q_real q_sigmoid_product(q_real x, q_real left, q_real rising, q_real falling, q_real right, q_real h) {
    q_real a = Q_C(1.0) + Q_EXP(-rising * (x - left));
    q_real b = Q_C(1.0) + Q_EXP(-falling * (x - right));
    return h / (a * b);
}
/*@ q_pi_shape needs q_le q_lt */
static q_real q_pi_shape(q_real x, q_real bl, q_real tl, q_real tr, q_real br, q_real h) {
    q_real s, z, t;
    if (q_le(x, bl)) {
        s = Q_C(0.0);
    } else if (q_le(x, Q_C(0.5) * (bl + tl))) {
        t = (x - bl) / (tl - bl);
        s = Q_C(2.0) * (t * t);
    } else if (q_lt(x, tl)) {
        t = (x - tl) / (tl - bl);
        s = Q_C(1.0) - Q_C(2.0) * (t * t);
    } else {
        s = Q_C(1.0);
    }
    if (q_le(x, tr)) {
        z = Q_C(1.0);
    } else if (q_le(x, Q_C(0.5) * (tr + br))) {
        t = (x - tr) / (br - tr);
        z = Q_C(1.0) - Q_C(2.0) * (t * t);
    } else if (q_lt(x, br)) {
        t = (x - br) / (br - tr);
        z = Q_C(2.0) * (t * t);
    } else {
        z = Q_C(0.0);
    }
    return h * s * z;
}
/*@ q_s_shape needs q_le q_lt */
static q_real q_s_shape(q_real x, q_real start, q_real end, q_real h) {
    q_real t;
    if (q_le(x, start)) return h * Q_C(0.0);
    if (q_le(x, Q_C(0.5) * (start + end))) {
        t = (x - start) / (end - start);
        return h * (Q_C(2.0) * (t * t));
    }
    if (q_lt(x, end)) {
        t = (x - end) / (end - start);
        return h * (Q_C(1.0) - Q_C(2.0) * (t * t));
    }
    return h;
}
/*@ q_z_shape needs q_le q_lt */
static q_real q_z_shape(q_real x, q_real start, q_real end, q_real h) {
    q_real t;
    if (q_le(x, start)) return h;
    if (q_le(x, Q_C(0.5) * (start + end))) {
        t = (x - start) / (end - start);
        return h * (Q_C(1.0) - Q_C(2.0) * (t * t));
    }
    if (q_lt(x, end)) {
        t = (x - end) / (end - start);
        return h * (Q_C(2.0) * (t * t));
    }
    return h * Q_C(0.0);
}
/*@ q_ramp needs q_eq q_lt q_le q_ge */
static q_real q_ramp(q_real x, q_real start, q_real end, q_real h) {
    if (q_eq(start, end)) return h * Q_C(0.0);
    if (q_lt(start, end)) {
        if (q_le(x, start)) return h * Q_C(0.0);
        if (q_ge(x, end)) return h;
        return h * (x - start) / (end - start);
    }
    if (q_ge(x, start)) return h * Q_C(0.0);
    if (q_le(x, end)) return h;
    return h * (start - x) / (start - end);
}
/*@ q_cosine needs q_lt q_gt */
static q_real q_cosine(q_real x, q_real center, q_real width, q_real h) {
    if (q_lt(x, center - Q_C(0.5) * width) || q_gt(x, center + Q_C(0.5) * width)) return h * Q_C(0.0);
    return h * (Q_C(0.5) * (Q_C(1.0) + Q_COS(Q_C(2.0) / width * Q_C(3.141592653589793) * (x - center))));
}
/*@ q_spike */
static q_real q_spike(q_real x, q_real center, q_real width, q_real h) {
    return h * Q_EXP(-Q_FABS(Q_C(10.0) / width * (x - center)));
}
/*@ q_concave needs q_le q_lt q_gt */
static q_real q_concave(q_real x, q_real inflection, q_real end, q_real h) {
    if (q_le(inflection, end)) {
        if (q_lt(x, end)) return h * (end - inflection) / (Q_C(2.0) * end - inflection - x);
    } else if (q_gt(x, end)) {
        return h * (inflection - end) / (inflection - Q_C(2.0) * end + x);
    }
    return h;
}
/*@ q_discrete needs q_le q_ge q_eq */
static q_real q_discrete(const q_real *xs, const q_real *ys, int n, q_real x) {
    int lo = 0, hi = 0;
    if (q_le(x, xs[0])) return ys[0];
    if (q_ge(x, xs[n - 1])) return ys[n - 1];
    while (lo < n && xs[lo] < x) lo++;
    if (q_eq(x, xs[lo])) return ys[lo];
    hi = lo;
    while (hi < n && xs[hi] <= x) hi++;
    if (hi > n - 1) hi = n - 1;
    lo -= 1;
    return (ys[hi] - ys[lo]) / (xs[hi] - xs[lo]) * (x - xs[lo]) + ys[lo];
}
/*@ q_centroid */
/* fuzzylite's centroid over the samples lo..hi, in four partial sums as the engine adds. */
static q_real q_centroid(const q_real *xs, const q_real *ys, int lo, int hi) {
    q_real a[4] = {Q_C(0.0), Q_C(0.0), Q_C(0.0), Q_C(0.0)}, m[4] = {Q_C(0.0), Q_C(0.0), Q_C(0.0), Q_C(0.0)};
    int len = hi - lo, chunks = (hi - lo) / 4, c, k, i;
    const q_real *x = xs + lo, *y = ys + lo;
    for (c = 0; c < chunks; c++) {
        for (k = 0; k < 4; k++) {
            m[k] += y[4 * c + k] * x[4 * c + k];
            a[k] += y[4 * c + k];
        }
    }
    for (i = 4 * chunks; i < len; i++) {
        m[0] += y[i] * x[i];
        a[0] += y[i];
    }
    return ((m[0] + m[1]) + (m[2] + m[3])) / ((a[0] + a[1]) + (a[2] + a[3]));
}
/*@ q_bisector needs q_le */
/* fuzzylite's bisector: areas from both ends, always extending the smaller. */
static q_real q_bisector(const q_real *ys, int n, q_real min, q_real max) {
    q_real dx = (max - min) / (q_real)n, la = Q_C(0.0), ra = Q_C(0.0), xl = min, xr = max;
    int left = 0, right = 0, i;
    for (i = 0; i < n; i++) {
        if (q_le(la, ra)) {
            xl = min + ((q_real)left + Q_C(0.5)) * dx;
            la += ys[left];
            left++;
        } else {
            xr = max - ((q_real)right + Q_C(0.5)) * dx;
            ra += ys[n - 1 - right];
            right++;
        }
    }
    return (la * xr + ra * xl) / (la + ra);
}
/*@ q_som needs q_gt */
static q_real q_som(const q_real *xs, const q_real *ys, int n, q_real min) {
    q_real ymax = Q_C(-1.0), x = min;
    int i;
    for (i = 0; i < n; i++) {
        if (q_gt(ys[i], ymax)) {
            ymax = ys[i];
            x = xs[i];
        }
    }
    return x;
}
/*@ q_lom needs q_ge */
static q_real q_lom(const q_real *xs, const q_real *ys, int n, q_real max) {
    q_real ymax = Q_C(-1.0), x = max;
    int i;
    for (i = 0; i < n; i++) {
        if (q_ge(ys[i], ymax)) {
            ymax = ys[i];
            x = xs[i];
        }
    }
    return x;
}
/*@ q_mom needs q_gt q_eq q_lt */
/* fuzzylite's mean of maximum: the middle of the first plateau of the maximum. */
static q_real q_mom(const q_real *xs, const q_real *ys, int n, q_real min, q_real max) {
    q_real ymax = Q_C(-1.0), xs_ = min, xl = max;
    int same = 0, i;
    for (i = 0; i < n; i++) {
        q_real y = ys[i];
        if (q_gt(y, ymax)) {
            ymax = y;
            xs_ = xs[i];
            xl = xs[i];
            same = 1;
        } else if (q_eq(y, ymax) && same) {
            xl = xs[i];
        } else if (q_lt(y, ymax)) {
            same = 0;
        }
    }
    return (xl + xs_) / Q_C(2.0);
}
/*@ q_m_centroid */
/* MATLAB's centroid over lo..hi; 0 when the set is empty. */
static int q_m_centroid(const q_real *xs, const q_real *ys, int lo, int hi, q_real *v) {
    q_real m = Q_C(0.0), a = Q_C(0.0);
    int i;
    for (i = lo; i < hi; i++) {
        m += ys[i] * xs[i];
        a += ys[i];
    }
    if (!(a > Q_C(0.0))) return 0;
    *v = m / a;
    return 1;
}
/*@ q_m_bisector */
/* MATLAB's bisector: the first point where the running sum reaches half the total. */
static int q_m_bisector(const q_real *xs, const q_real *ys, int lo, int hi, q_real *v) {
    q_real total = Q_C(0.0), run = Q_C(0.0);
    int i;
    for (i = lo; i < hi; i++) total += ys[i];
    if (isnan(total) || total <= Q_C(0.0)) return 0;
    for (i = lo; i < hi; i++) {
        run += ys[i];
        if (run >= total / Q_C(2.0)) {
            *v = xs[i];
            return 1;
        }
    }
    *v = xs[hi - 1];
    return 1;
}
/*@ q_m_maxima */
/* MATLAB's maxima over lo..hi (mode 0: smallest |x|, 1: mean, 2: largest |x|). */
static int q_m_maxima(const q_real *xs, const q_real *ys, int lo, int hi, int mode, q_real *v) {
    q_real ymax = Q_C(0.0), sum = Q_C(0.0), best = Q_C(0.0);
    int i, count = 0;
    for (i = lo; i < hi; i++) ymax = Q_FMAX(ymax, ys[i]);
    if (ymax <= Q_C(0.0)) return 0;
    for (i = lo; i < hi; i++) {
        if (ys[i] != ymax) continue;
        if (count == 0) best = xs[i];
        else if (mode == 0 && Q_FABS(xs[i]) < Q_FABS(best)) best = xs[i];
        else if (mode == 2 && Q_FABS(xs[i]) > Q_FABS(best)) best = xs[i];
        sum += xs[i];
        count++;
    }
    *v = mode == 1 ? sum / (q_real)count : best;
    return 1;
}
/*@ q_pq */
/* The order std::priority_queue pops items (rule indices) by their degree: heap insertions
 * and pops written as libstdc++ does them, so ties come out as fuzzylite fires them.
 * less(a, b) is deg[a] < deg[b] (highest first) or deg[a] > deg[b] (lowest first). */
static int q_less(const q_real *deg, int highest, int a, int b) { return highest ? deg[a] < deg[b] : deg[a] > deg[b]; }
static void q_sift_up(const q_real *deg, int highest, int *h, int hole, int top, int value) {
    while (hole > top) {
        int parent = (hole - 1) / 2;
        if (!q_less(deg, highest, h[parent], value)) break;
        h[hole] = h[parent];
        hole = parent;
    }
    h[hole] = value;
}
static void q_adjust(const q_real *deg, int highest, int *h, int len, int value) {
    int hole = 0, second = 0;
    while (len >= 1 && second < (len - 1) / 2) {
        second = 2 * (second + 1);
        if (q_less(deg, highest, h[second], h[second - 1])) second--;
        h[hole] = h[second];
        hole = second;
    }
    if (len >= 2 && len % 2 == 0 && second == (len - 2) / 2) {
        second = 2 * (second + 1);
        h[hole] = h[second - 1];
        hole = second - 1;
    }
    q_sift_up(deg, highest, h, hole, 0, value);
}
static void q_pq_order(const q_real *deg, int highest, const int *items, int n, int *heap, int *order) {
    int len = 0, i, k = 0;
    for (i = 0; i < n; i++) {
        heap[len++] = items[i];
        q_sift_up(deg, highest, heap, len - 1, 0, items[i]);
    }
    while (len > 0) {
        order[k++] = heap[0];
        if (len > 1) {
            int value = heap[len - 1];
            heap[len - 1] = heap[0];
            q_adjust(deg, highest, heap, len - 1, value);
        }
        len--;
    }
}
/*@ q_pq_highest needs q_pq */
static void q_pq_highest(const q_real *deg, const int *items, int n, int *heap, int *order) { q_pq_order(deg, 1, items, n, heap, order); }
/*@ q_pq_lowest needs q_pq */
static void q_pq_lowest(const q_real *deg, const int *items, int n, int *heap, int *order) { q_pq_order(deg, 0, items, n, heap, order); }
/*@ q_t_minimum */
static q_real q_t_minimum(q_real a, q_real b) { return Q_FMIN(a, b); }
/*@ q_t_algebraic_product */
static q_real q_t_algebraic_product(q_real a, q_real b) { return a * b; }
/*@ q_t_bounded_difference */
static q_real q_t_bounded_difference(q_real a, q_real b) { return Q_FMAX(Q_C(0.0), a + b - Q_C(1.0)); }
/*@ q_t_drastic_product needs q_eq */
static q_real q_t_drastic_product(q_real a, q_real b) { return q_eq(Q_FMAX(a, b), Q_C(1.0)) ? Q_FMIN(a, b) : Q_C(0.0); }
/*@ q_t_einstein_product */
static q_real q_t_einstein_product(q_real a, q_real b) { return (a * b) / (Q_C(2.0) - (a + b - a * b)); }
/*@ q_t_hamacher_product needs q_eq */
static q_real q_t_hamacher_product(q_real a, q_real b) { return q_eq(a + b, Q_C(0.0)) ? Q_C(0.0) : (a * b) / (a + b - a * b); }
/*@ q_t_nilpotent_minimum needs q_gt */
static q_real q_t_nilpotent_minimum(q_real a, q_real b) { return q_gt(a + b, Q_C(1.0)) ? Q_FMIN(a, b) : Q_C(0.0); }
/*@ q_s_maximum */
static q_real q_s_maximum(q_real a, q_real b) { return Q_FMAX(a, b); }
/*@ q_s_algebraic_sum */
static q_real q_s_algebraic_sum(q_real a, q_real b) { return a + b - a * b; }
/*@ q_s_bounded_sum */
static q_real q_s_bounded_sum(q_real a, q_real b) { return Q_FMIN(Q_C(1.0), a + b); }
/*@ q_s_drastic_sum needs q_eq */
static q_real q_s_drastic_sum(q_real a, q_real b) { return q_eq(Q_FMIN(a, b), Q_C(0.0)) ? Q_FMAX(a, b) : Q_C(1.0); }
/*@ q_s_einstein_sum */
static q_real q_s_einstein_sum(q_real a, q_real b) { return (a + b) / (Q_C(1.0) + a * b); }
/*@ q_s_hamacher_sum needs q_eq */
static q_real q_s_hamacher_sum(q_real a, q_real b) { return q_eq(a * b, Q_C(1.0)) ? Q_C(1.0) : (a + b - Q_C(2.0) * a * b) / (Q_C(1.0) - a * b); }
/*@ q_s_nilpotent_maximum needs q_lt */
static q_real q_s_nilpotent_maximum(q_real a, q_real b) { return q_lt(a + b, Q_C(1.0)) ? Q_FMAX(a, b) : Q_C(1.0); }
/*@ q_s_normalized_sum */
static q_real q_s_normalized_sum(q_real a, q_real b) { return (a + b) / Q_FMAX(Q_C(1.0), a + b); }
/*@ q_s_unbounded_sum */
static q_real q_s_unbounded_sum(q_real a, q_real b) { return a + b; }
/*@ q_h_not */
static q_real q_h_not(q_real x) { return Q_C(1.0) - x; }
/*@ q_h_very */
static q_real q_h_very(q_real x) { return x * x; }
/*@ q_h_somewhat */
static q_real q_h_somewhat(q_real x) { return Q_SQRT(x); }
/*@ q_h_extremely needs q_le */
static q_real q_h_extremely(q_real x) {
    q_real y;
    if (q_le(x, Q_C(0.5))) return Q_C(2.0) * x * x;
    y = Q_C(1.0) - x;
    return Q_C(1.0) - Q_C(2.0) * y * y;
}
/*@ q_h_seldom needs q_le */
static q_real q_h_seldom(q_real x) {
    if (q_le(x, Q_C(0.5))) return Q_SQRT(Q_C(0.5) * x);
    return Q_C(1.0) - Q_SQRT(Q_C(0.5) * (Q_C(1.0) - x));
}
/*@ q_h_any */
static q_real q_h_any(q_real x) { (void)x; return Q_C(1.0); }
