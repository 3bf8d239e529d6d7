// Bicubic lookup in a row-major uint16 map: Ceres' BiCubicInterpolator over
// a Grid2D<uint16_t, 1> (cubic Hermite / Catmull-Rom splines along the rows,
// then down the columns; samples beyond the map clamped to its border), with
// the same floating-point operations in the same order, so the same bits.
//
// Hand-written for speed: Ceres' generic version (Eigen 1-vectors, a clamped
// read per sample, derivatives always) was a quarter of the local solve and of
// the global scans (perf, 2026-12-25). Here the 4 x 4 stencil is read directly
// where it lies inside the map, and Value() skips the derivatives. Test
// `Refine.BicubicMapIsCeresBicubicInterpolator` checks the bits against Ceres'
// inside the map, at its borders and beyond them.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace calica {

class BicubicMap {
 public:
  // data: rows x cols values, row-major; not owned (must outlive the map).
  BicubicMap(const uint16_t* data, int rows, int cols) : data_(data), rows_(rows), cols_(cols) {}

  // The value at (r, c) (r down the rows, c along them; integer coordinates
  // are the samples) and its derivatives along r and c (either may be null).
  void Evaluate(double r, double c, double* f, double* dfdr, double* dfdc) const {
    const int row = static_cast<int>(std::floor(r)), col = static_cast<int>(std::floor(c));
    double p[4][4];
    Stencil(row, col, p);
    const double x = c - col, y = r - row;
    double fr[4], dfr[4];
    for (int i = 0; i < 4; ++i) Spline(p[i][0], p[i][1], p[i][2], p[i][3], x, &fr[i], &dfr[i]);
    Spline(fr[0], fr[1], fr[2], fr[3], y, f, dfdr);
    if (dfdc) Spline(dfr[0], dfr[1], dfr[2], dfr[3], y, dfdc, nullptr);
  }

  double Value(double r, double c) const {
    const int row = static_cast<int>(std::floor(r)), col = static_cast<int>(std::floor(c));
    double p[4][4];
    Stencil(row, col, p);
    const double x = c - col;
    double fr[4], f;
    for (int i = 0; i < 4; ++i) Spline(p[i][0], p[i][1], p[i][2], p[i][3], x, &fr[i], nullptr);
    Spline(fr[0], fr[1], fr[2], fr[3], r - row, &f, nullptr);
    return f;
  }

 private:
  // Ceres' CubicHermiteSpline: f(x) on [p1, p2] with tangents (p2 - p0) / 2
  // and (p3 - p1) / 2, and f'(x).
  static void Spline(double p0, double p1, double p2, double p3, double x, double* f, double* dfdx) {
    const double a = 0.5 * (-p0 + 3.0 * p1 - 3.0 * p2 + p3);
    const double b = 0.5 * (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3);
    const double c = 0.5 * (-p0 + p2);
    const double d = p1;
    if (f) *f = d + x * (c + x * (b + x * a));
    if (dfdx) *dfdx = c + x * (2.0 * b + 3.0 * a * x);
  }

  // The samples of rows row-1 .. row+2 and columns col-1 .. col+2, clamped.
  void Stencil(int row, int col, double p[4][4]) const {
    if (row >= 1 && row + 2 < rows_ && col >= 1 && col + 2 < cols_) {
      const uint16_t* d = data_ + static_cast<long>(row - 1) * cols_ + (col - 1);
      for (int i = 0; i < 4; ++i, d += cols_)
        for (int j = 0; j < 4; ++j) p[i][j] = static_cast<double>(d[j]);
      return;
    }
    for (int i = 0; i < 4; ++i) {
      const long ri = std::min(std::max(row - 1 + i, 0), rows_ - 1);
      for (int j = 0; j < 4; ++j) p[i][j] = static_cast<double>(data_[ri * cols_ + std::min(std::max(col - 1 + j, 0), cols_ - 1)]);
    }
  }

  const uint16_t* data_;
  int rows_, cols_;
};

}  // namespace calica
