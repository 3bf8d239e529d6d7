// Procedural noise for the materials' textures (scene.cc): hashed value
// noise on a unit lattice and its fractal sum (fBm).
//
// Fbm evaluates up to four octaves at once in SSE4.1 lanes (where the CPU
// has them; else the reference below); the lanes do the
// same IEEE single-precision operations in the same order as the scalar
// reference (FbmScalar), and SSE does not contract a * b + c, so the
// two give the same bits (tests/scenes/noise_test.cc). The textures are most
// of a camera frame beyond the ray casting (`calica bench sim`).
#pragma once

#include <cstdint>

namespace calica::noise {

// Smooth value noise in [0, 1] on a unit lattice, hashed from (seed, cell).
float ValueNoise(uint64_t seed, float x, float y);

// sum_o 0.5^(o+1) ValueNoise(seed + o, x 2.03^o, y 2.03^o) / sum_o 0.5^(o+1),
// o < octaves.
float Fbm(uint64_t seed, float x, float y, int octaves);
float FbmScalar(uint64_t seed, float x, float y, int octaves);  // reference, one octave at a time
// Whether Fbm takes the four-lane path on this CPU (else it is FbmScalar).
bool FbmUsesLanes();

// Hashed value in [0, 1) of an integer cell (per-brick, per-window variation).
float CellHash(uint64_t seed, int64_t i, int64_t j, uint64_t purpose);

}  // namespace calica::noise
