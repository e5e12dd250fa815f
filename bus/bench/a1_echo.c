/* The reference for `bound bench latency`: the least a controller can do on LCM.
 * Subscribes to A1_STATE with Debian's liblcm and lcm-gen's C types and answers
 * each state at once with an A1_COMMAND of its tick (damping, no computation).
 * Usage: a1_echo LCM_URL. Stops on SIGTERM or SIGINT. */
#include <lcm/lcm.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include "bound_a1_command_t.h"
#include "bound_a1_state_t.h"

static lcm_t *lcm;
static volatile sig_atomic_t stopping = 0;

static void on_stop(int sig) { (void)sig; stopping = 1; }

static void on_state(const lcm_recv_buf_t *rbuf, const char *channel, const bound_a1_state_t *s, void *user) {
    (void)rbuf; (void)channel; (void)user;
    bound_a1_command_t c;
    memset(&c, 0, sizeof c);
    c.utime = s->utime;
    c.tick = s->tick;
    c.mode = BOUND_A1_COMMAND_T_MODE_DAMPING;
    bound_a1_command_t_publish(lcm, "A1_COMMAND", &c);
}

int main(int argc, char **argv) {
    if (argc != 2) {
        fprintf(stderr, "usage: a1_echo LCM_URL\n");
        return 2;
    }
    lcm = lcm_create(argv[1]);
    if (!lcm) {
        fprintf(stderr, "a1_echo: cannot open LCM on %s\n", argv[1]);
        return 1;
    }
    signal(SIGTERM, on_stop);
    signal(SIGINT, on_stop);
    bound_a1_state_t_subscribe(lcm, "A1_STATE", on_state, NULL);
    fprintf(stderr, "a1_echo: answering A1_STATE on %s\n", argv[1]);
    while (!stopping) {
        lcm_handle_timeout(lcm, 100);
    }
    lcm_destroy(lcm);
    return 0;
}
