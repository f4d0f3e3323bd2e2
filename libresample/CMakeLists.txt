# SPDX-License-Identifier: GPL-3.0-or-later
# Core of fovea: the volume type, the FFT layer and (later) the resampling
# operators. Plain C++ over FFTW; no ITK, no file IO.
add_library(fovea_resample STATIC
  volume.cpp
  output_grid.cpp
  axis_operator.cpp
  frequency_axis.cpp
  spectrum_matched.cpp
  spatial_axis.cpp
  separable_resample.cpp
  label_resample.cpp
  fft_plan_cache.cpp
  kernels.cpp
  shear_factorization.cpp
  beam_shear.cpp
  affine_resample.cpp
  gradient_estimators.cpp
)
target_include_directories(fovea_resample PUBLIC ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(fovea_resample
  PUBLIC Threads::Threads
  PRIVATE PkgConfig::FFTW3F ${FFTW3F_THREADS_LIBRARY})
