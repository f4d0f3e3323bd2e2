#pragma once
// fvr-project's --spectrum-cache file: the padded half spectrum of a volume,
// stored so later previews of the same volume skip the 3-D FFT. The header
// records the volume's checksum and the spectrum parameters; a cache made
// from other data or parameters is refused, never silently used.
//
// Layout: "FOVEA-SPECTRUM 1\n", one line of JSON (geometry, parameters,
// checksum, encoding, scale, bins), then the bins: float pairs, or int16
// pairs scaled by `scale` (one linear scale per volume, as [W&R] store it).
#include <cstdint>
#include <optional>
#include <string>

#include "libfvr/volume_spectrum.hpp"

namespace fovea::io {

enum class SpectrumEncoding { float32, int16 };

// FNV-1a over the samples and the geometry: identifies the data a cache came from.
std::uint64_t volume_checksum(const Volume& v);

// Throws InputError("FILE: problem") for unreadable or corrupt files and for
// caches whose checksum or parameters do not match; returns nullopt when the
// file does not exist.
std::optional<VolumeSpectrum> load_spectrum_cache(const std::string& path, const Volume& volume, const SpectrumOptions& options);

// Atomic write. Returns the largest quantisation error relative to the largest bin (0 for float).
double save_spectrum_cache(const std::string& path, const VolumeSpectrum& spectrum, const Volume& volume,
                           SpectrumEncoding encoding);

}  // namespace fovea::io
