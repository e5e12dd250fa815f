/* Interop partner for bound's tests, compiled against Debian's lcm-gen C
 * output and liblcm. The test generates `types.inc` (includes, sample
 * fill functions and the TYPES table) from the schema.
 *
 *   interop hashes                     print "package.type <fingerprint hex>" per type
 *   interop encode TYPE                print the sample message's bytes as hex
 *   interop check TYPE HEX             exit 0 if HEX decodes to the sample
 *   interop publish TYPE CHANNEL N     publish the sample N times over LCM
 *   interop subscribe TYPE CHANNEL MS  exit 0 once a message equal to the sample arrives
 */
#include <inttypes.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <lcm/lcm.h>

typedef struct {
    const char *name;
    int64_t (*hash)(void);
    int (*encode)(uint8_t **out);
    int (*check)(const uint8_t *buf, int len);
} type_entry;

#include "types.inc"

static const type_entry *find(const char *name) {
    for (size_t i = 0; i < sizeof(TYPES) / sizeof(TYPES[0]); i++)
        if (strcmp(TYPES[i].name, name) == 0) return &TYPES[i];
    fprintf(stderr, "unknown type %s\n", name);
    exit(3);
}

static uint8_t *unhex(const char *s, int *len) {
    *len = (int)strlen(s) / 2;
    uint8_t *b = malloc(*len + 1);
    for (int i = 0; i < *len; i++) sscanf(s + 2 * i, "%2hhx", &b[i]);
    return b;
}

static const type_entry *wanted;
static int matched = 0;

static void on_message(const lcm_recv_buf_t *rbuf, const char *channel, void *user) {
    (void)channel; (void)user;
    if (wanted->check(rbuf->data, (int)rbuf->data_size) == 0) matched = 1;
}

int main(int argc, char **argv) {
    if (argc >= 2 && strcmp(argv[1], "hashes") == 0) {
        for (size_t i = 0; i < sizeof(TYPES) / sizeof(TYPES[0]); i++)
            printf("%s %016" PRIx64 "\n", TYPES[i].name, (uint64_t)TYPES[i].hash());
        return 0;
    }
    if (argc >= 3 && strcmp(argv[1], "encode") == 0) {
        uint8_t *buf;
        int n = find(argv[2])->encode(&buf);
        for (int i = 0; i < n; i++) printf("%02x", buf[i]);
        printf("\n");
        return 0;
    }
    if (argc >= 4 && strcmp(argv[1], "check") == 0) {
        int len;
        uint8_t *b = unhex(argv[3], &len);
        return find(argv[2])->check(b, len);
    }
    if (argc >= 5 && strcmp(argv[1], "publish") == 0) {
        lcm_t *lcm = lcm_create(NULL);
        if (!lcm) return 4;
        uint8_t *buf;
        int n = find(argv[2])->encode(&buf);
        for (int i = 0; i < atoi(argv[4]); i++) {
            if (lcm_publish(lcm, argv[3], buf, n) < 0) return 5;
            usleep(10000);
        }
        lcm_destroy(lcm);
        return 0;
    }
    if (argc >= 5 && strcmp(argv[1], "subscribe") == 0) {
        wanted = find(argv[2]);
        lcm_t *lcm = lcm_create(NULL);
        if (!lcm) return 4;
        lcm_subscribe(lcm, argv[3], on_message, NULL);
        printf("ready\n");
        fflush(stdout);
        int left = atoi(argv[4]);
        while (!matched && left > 0) {
            lcm_handle_timeout(lcm, 50);
            left -= 50;
        }
        lcm_destroy(lcm);
        return matched ? 0 : 1;
    }
    fprintf(stderr, "usage: see the comment at the top of interop.c\n");
    return 2;
}
