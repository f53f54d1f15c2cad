/* qfi's C runtime of the QFI gate: the history rings, the encodings and the argmax that
 * `qfi gate export-c` copies into every generated controller, as `gate::History`,
 * `Gate::encode_register` and `gate::argmax` compute them. What follows the marker line below is
 * copied as it stands, after the prelude (`q_real`, `Q_C`, `Q_SQRT`, `Q_FMAX`) and the KB
 * runtime; a unit test compiles this file on its own in both arithmetics. */
/*@ gate */

/* A history of capacity cap in a ring written twice (at i and i + cap), newest last. */
static void q_hist_push(double *buf, int *head, int *len, int cap, double v) {
    buf[*head] = v;
    buf[*head + cap] = v;
    *head = (*head + 1) % cap;
    *len = *len + 1 < cap ? *len + 1 : cap;
}

/* The value `back` samples ago (the oldest kept while the history is shorter) and the window
 * of the last `window` values; the qubit's P(|1>) and amplitudes sqrt(1-p), sqrt(p).
 * encoding 0: direct; 1: histogram (mid-rank); 2: ecdf. */
static void q_encode(const double *buf, int head, int len, int cap, int back, int window, int encoding, q_real *p,
                     q_real *a0, q_real *a1) {
    int end = head + cap, n = window < len ? window : len, i, below = 0, equal = 0, at_most = 0;
    int from = len - 1 - back < 0 ? 0 : len - 1 - back;
    q_real v = (q_real)buf[end - len + from], x;
    for (i = end - n; i < end; i++) {
        x = (q_real)buf[i];
        below += x < v;
        equal += x == v;
        at_most += x <= v;
    }
    if (encoding == 1) {
        x = ((q_real)below + Q_C(0.5) * (q_real)equal) / (q_real)n;
    } else if (encoding == 2) {
        x = (q_real)at_most / (q_real)n;
    } else {
        x = v;
    }
    *p = x;
    *a0 = Q_SQRT(Q_FMAX(Q_C(1.0) - x, Q_C(0.0)));
    *a1 = Q_SQRT(Q_FMAX(x, Q_C(0.0)));
}

/* The first state of largest probability, within 1e-15 (the state vector's argmax). */
static int q_argmax(const q_real *pr, int n) {
    int best = 0, i;
    for (i = 0; i < n; i++)
        if (pr[i] > pr[best] + Q_C(1e-15)) best = i;
    return best;
}
