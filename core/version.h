#pragma once
namespace calica {
inline constexpr const char* kCalicaVersion = "0.1.0";
}
