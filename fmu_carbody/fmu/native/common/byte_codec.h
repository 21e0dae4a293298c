/* Little-endian byte codec and FNV-1a 64 checksum shared by the serialised FMU state
 * (fmu_base.c, docs/design.md §7.5) and the measured-profile resource (track_model.c,
 * §9.1): one definition of the bytes both formats are made of. */
#ifndef BYTE_CODEC_H
#define BYTE_CODEC_H

#include <stddef.h>
#include <stdint.h>
#include <string.h>

static inline uint64_t le_get_u64(const unsigned char *p) {
    uint64_t v = 0;
    for (int i = 7; i >= 0; i--) v = (v << 8) | p[i];
    return v;
}

static inline void le_put_u64(unsigned char *p, uint64_t v) {
    for (int i = 0; i < 8; i++) p[i] = (unsigned char)(v >> (8 * i));
}

static inline double le_get_f64(const unsigned char *p) {
    uint64_t bits = le_get_u64(p);
    double v;
    memcpy(&v, &bits, sizeof v);
    return v;
}

static inline uint64_t fnv1a64(const unsigned char *p, size_t n) {
    uint64_t h = 14695981039346656037ull;
    for (size_t i = 0; i < n; i++) {
        h ^= p[i];
        h *= 1099511628211ull;
    }
    return h;
}

#endif
