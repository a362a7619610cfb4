// The 8-pixel pattern's Huber energy at sub-pixel positions, the inner kernel of the
// immature points' epipolar search (DSO TPAMI 2018 sec. IV-D, PAPER.md eq. 16-17) and of the
// window BA's candidate energies (sec. IV-A, eq. 4-5):
//   E = sum_k huber(I(x_k, y_k) - ref_k),  x_k = float(ux + ox_k), y_k = float(uy + oy_k),
// I the bilinear intensity of a (I, dI/dx, dI/dy) image (PyramidLevel::InterpolateIntensity's
// operations), huber(r) = m (2 |r| - m) with m = min(|r|, k) (= r^2 or k (2 |r| - k)), the
// terms summed in pattern order from 0.
//
// Two implementations of the same IEEE operations in the same order, so the same bits:
//  * portable: one lane per pattern pixel in plain C++ (what the compiler makes of it);
//  * AVX2 (x86-64 GCC / clang, picked at run time when the CPU has it): the 8 pixels' float
//    coordinates, bilinear weights and intensities in one 8-float register (the four
//    corners by gathers), r and the Huber terms in two 4-double registers, no FMA; the
//    final sum stays sequential in pattern order.
// PatternHuberEnergy dispatches; the two named variants exist for the tests (AVX2 == portable
// bit for bit) and the benchmark.
#pragma once

#include "dvio/frontend/photometric_residual.h"

namespace dvio {

struct PatternEnergyArgs {
  const float* image = nullptr;  // (I, dI/dx, dI/dy) per pixel, row major (PyramidLevel::data)
  int width = 0, height = 0;
  const double* ox = nullptr;    // kPatternSize offsets (pixels) added to the centre in double
  const double* oy = nullptr;
  const double* ref = nullptr;   // kPatternSize reference intensities (r_k = I_k - ref_k)
  double huber = 9.0;            // Huber threshold (intensity units)
  // true: a pattern pixel with !(x >= 0 && y >= 0 && x < width - 1 && y < height - 1) (float)
  // gives kOutsideEnergy (the trace's test); false: the caller has checked the footprint.
  bool check_inside = true;
};

inline constexpr double kPatternOutsideEnergy = 1e10;

double PatternHuberEnergy(const PatternEnergyArgs& a, double ux, double uy);
// PatternHuberEnergy at the n centres u_i = u0 + min(i step, max_t) dir (each coordinate
// u0 + t dir, as Eigen's u0 + t * dir) into out[i]: the same values, the dispatch and the
// kernel's set-up once per line (the trace's discrete search: up to 100 centres per point).
void PatternHuberEnergiesOnLine(const PatternEnergyArgs& a, double u0x, double u0y, double dir_x, double dir_y,
                                double step, double max_t, int n, double* out);
// The 8 pattern pixels' bilinear (I, dI/dx, dI/dy) at x_k = float(ux + ox_k), y_k =
// float(uy + oy_k) into out[k][0..2] (PyramidLevel::Interpolate's operations per channel, so
// its bits; out[k][3] unspecified); false when a.check_inside and a pixel fails the energy's
// inside test (out is then unspecified). Only a.image, width, height, ox, oy and check_inside are read. The
// trace's sub-pixel Gauss-Newton steps. PatternSamplesPortable: the plain C++ loop.
bool PatternSamples(const PatternEnergyArgs& a, double ux, double uy, float (*out)[4]);
bool PatternSamplesPortable(const PatternEnergyArgs& a, double ux, double uy, float (*out)[4]);
double PatternHuberEnergyPortable(const PatternEnergyArgs& a, double ux, double uy);
// The AVX2 kernel (falls back to the portable one when not compiled in or the image has
// 2^31 / 3 pixels or more); PatternEnergyAvx2Available() says whether it runs.
double PatternHuberEnergyAvx2(const PatternEnergyArgs& a, double ux, double uy);
bool PatternEnergyAvx2Available();

}  // namespace dvio
