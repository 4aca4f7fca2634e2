/*
 * track.c: an adaptive controller of adaptarm in a C control loop.
 *
 * Loads a scenario (e.g. the Panda with the Slotine-Li controller and the gradient law on its base
 * parameters), makes its controller and its plant, and runs the sampled loop the way adaptarm's
 * engine does in its sampled mode: at t_k = k T the controller steps on the measured q, qd and
 * gives the torque, which is held while the plant is integrated to t_{k+1} by RK4 with the
 * scenario's sub-steps. Each row (t, q, qd, tau, theta_hat) is written with 17 significant digits,
 * so a test can compare it with adaptarm.simulate of the same scenario (tests/test_capi.py: 1e-12).
 *
 * With --time REPS it then replays the run's measurements through the controller REPS times and
 * prints the time of one adaptarm_controller_step (best and median of the repetitions).
 *
 * Build (from the repository root, after cargo build --release -p adaptarm-capi):
 *     cc -O2 -std=c99 -Iinclude examples/c/track.c -Ltarget/release -ladaptarm \
 *        -Wl,-rpath,"$PWD/target/release" -lm -o track
 *     ./track [--out run.txt] [--time 200] scenario.toml
 */

#define _POSIX_C_SOURCE 199309L

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "adaptarm.h"

/* Every call returns a status; on a failure say which call and why, and stop. */
#define CHECK(call)                                                                          \
    do {                                                                                     \
        AdaptarmStatus status_ = (call);                                                     \
        if (status_ != ADAPTARM_STATUS_OK) {                                                 \
            fprintf(stderr, "track: %s failed: %s\n  %s\n", #call, adaptarm_status_name((int)status_), \
                    adaptarm_last_error());                                                  \
            exit(1);                                                                         \
        }                                                                                    \
    } while (0)

static void *alloc_doubles(size_t count) {
    void *p = calloc(count > 0 ? count : 1, sizeof(double));
    if (p == NULL) {
        fprintf(stderr, "track: out of memory\n");
        exit(1);
    }
    return p;
}

/* dx = f(t, x) = [qd, FD(q, qd, tau)] for the held torque tau; x = [q, qd]. */
static void derivative(AdaptarmPlant *plant, double t, const double *x, const double *tau, size_t n, double *dx) {
    memcpy(dx, x + n, n * sizeof(double));
    CHECK(adaptarm_plant_forward_dynamics(plant, t, x, x + n, tau, n, dx + n));
}

/* One RK4 step of size h from t, in the order of operations of crates/sim/src/rk4.rs. */
static void rk4_step(AdaptarmPlant *plant, double t, double h, double *x, const double *tau, size_t n, double *k1,
                     double *k2, double *k3, double *k4, double *tmp) {
    size_t d = 2 * n, i;
    double h2 = 0.5 * h, h6;
    derivative(plant, t, x, tau, n, k1); /* k1 = f(t, x) */
    for (i = 0; i < d; i++) tmp[i] = x[i] + h2 * k1[i];
    derivative(plant, t + h2, tmp, tau, n, k2); /* k2 = f(t + h/2, x + h/2 k1) */
    for (i = 0; i < d; i++) tmp[i] = x[i] + h2 * k2[i];
    derivative(plant, t + h2, tmp, tau, n, k3); /* k3 = f(t + h/2, x + h/2 k2) */
    for (i = 0; i < d; i++) tmp[i] = x[i] + h * k3[i];
    derivative(plant, t + h, tmp, tau, n, k4); /* k4 = f(t + h, x + h k3) */
    h6 = h / 6.0;
    for (i = 0; i < d; i++) x[i] += h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]); /* x += h/6 (...) */
}

static double now_seconds(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int compare_doubles(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static void write_row(FILE *out, double t, const double *x, const double *tau, const double *theta, size_t n, size_t p) {
    size_t i;
    fprintf(out, "%.17g", t);
    for (i = 0; i < 2 * n; i++) fprintf(out, " %.17g", x[i]);
    for (i = 0; i < n; i++) fprintf(out, " %.17g", tau[i]);
    for (i = 0; i < p; i++) fprintf(out, " %.17g", theta[i]);
    fputc('\n', out);
}

int main(int argc, char **argv) {
    const char *scenario = NULL, *out_path = NULL;
    long reps = 0;
    int a;
    for (a = 1; a < argc; a++) {
        if (strcmp(argv[a], "--out") == 0 && a + 1 < argc) {
            out_path = argv[++a];
        } else if (strcmp(argv[a], "--time") == 0 && a + 1 < argc) {
            reps = strtol(argv[++a], NULL, 10);
        } else if (argv[a][0] != '-' && scenario == NULL) {
            scenario = argv[a];
        } else {
            scenario = NULL;
            break;
        }
    }
    if (scenario == NULL) {
        fprintf(stderr, "usage: %s [--out FILE] [--time REPS] SCENARIO.toml\n", argv[0]);
        return 2;
    }

    AdaptarmController *ctrl = NULL;
    AdaptarmPlant *plant = NULL;
    CHECK(adaptarm_controller_from_file(scenario, &ctrl));
    CHECK(adaptarm_plant_from_file(scenario, &plant));

    size_t n, p, substeps;
    int needs_velocity;
    double period, duration;
    CHECK(adaptarm_controller_dof(ctrl, &n));
    CHECK(adaptarm_controller_num_parameters(ctrl, &p));
    CHECK(adaptarm_controller_needs_velocity(ctrl, &needs_velocity));
    CHECK(adaptarm_plant_sampling(plant, &period, &duration, &substeps));

    /* the engine's control times: t_k = k T for k < K, t_K = duration */
    double periods = ceil(duration / period - 1e-9);
    size_t K = periods < 1.0 ? 1 : (size_t)periods;

    double *x = alloc_doubles(2 * n), *tau = alloc_doubles(n), *theta = alloc_doubles(p);
    double *k1 = alloc_doubles(2 * n), *k2 = alloc_doubles(2 * n), *k3 = alloc_doubles(2 * n);
    double *k4 = alloc_doubles(2 * n), *tmp = alloc_doubles(2 * n);
    double *times = alloc_doubles(K + 1), *measured = alloc_doubles((K + 1) * 2 * n);
    CHECK(adaptarm_plant_initial_state(plant, x, x + n, n));

    FILE *out = stdout;
    if (out_path != NULL) {
        out = fopen(out_path, "w");
        if (out == NULL) {
            perror(out_path);
            return 1;
        }
    }
    fprintf(out, "# adaptarm %s: t, q[%zu], qd[%zu], tau[%zu], theta_hat[%zu]\n", adaptarm_version(), n, n, n, p);

    size_t k, j;
    for (k = 0; k <= K; k++) {
        double t = k < K ? (double)k * period : duration;
        times[k] = t;
        memcpy(measured + k * 2 * n, x, 2 * n * sizeof(double));
        /* one sample: measure, step, send tau (held until the next sample) */
        CHECK(adaptarm_controller_step(ctrl, t, x, needs_velocity ? x + n : NULL, n, tau));
        CHECK(adaptarm_controller_theta_hat(ctrl, theta, p));
        write_row(out, t, x, tau, theta, n, p);
        if (k == K) break;
        /* the plant over [t_k, t_{k+1}] under the held torque, as the engine's sub-steps */
        double t0 = t, t1 = k + 1 < K ? (double)(k + 1) * period : duration;
        double h = (t1 - t0) / (double)substeps;
        for (j = 0; j < substeps; j++) {
            double ta = t0 + (double)j * h;
            double tb = j + 1 == substeps ? t1 : t0 + (double)(j + 1) * h;
            rk4_step(plant, ta, tb - ta, x, tau, n, k1, k2, k3, k4, tmp);
        }
    }
    if (out != stdout) fclose(out);

    double q_d[64], err = 0.0;
    if (n <= 64) {
        CHECK(adaptarm_controller_reference(ctrl, duration, q_d, NULL, NULL, n));
        for (j = 0; j < n; j++) err = fmax(err, fabs(x[j] - q_d[j]));
    }
    fprintf(stderr, "track: %zu joints, %zu parameters, %zu control steps of %g s; final |q - q_d|_inf = %.3g rad\n", n, p, K + 1,
            period, err);

    if (reps > 0) {
        /* replay the run's measurements: the same K + 1 steps, timed apart from the plant */
        double *per_step = alloc_doubles((size_t)reps);
        long r;
        for (r = 0; r < reps; r++) {
            const double *x0 = measured;
            CHECK(adaptarm_controller_reset(ctrl, times[0], x0, needs_velocity ? x0 + n : NULL, n));
            double start = now_seconds();
            for (k = 0; k <= K; k++) {
                const double *xk = measured + k * 2 * n;
                AdaptarmStatus s = adaptarm_controller_step(ctrl, times[k], xk, needs_velocity ? xk + n : NULL, n, tau);
                if (s != ADAPTARM_STATUS_OK) CHECK(s);
            }
            per_step[r] = (now_seconds() - start) / (double)(K + 1);
        }
        qsort(per_step, (size_t)reps, sizeof(double), compare_doubles);
        printf("adaptarm_controller_step: best %.3f us, median %.3f us per step (%ld repetitions of %zu steps; n = %zu, p = %zu)\n",
               1e6 * per_step[0], 1e6 * per_step[reps / 2], reps, K + 1, n, p);
        free(per_step);
    }

    CHECK(adaptarm_controller_free(ctrl));
    CHECK(adaptarm_plant_free(plant));
    free(x), free(tau), free(theta), free(k1), free(k2), free(k3), free(k4), free(tmp), free(times), free(measured);
    return 0;
}
