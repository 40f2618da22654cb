#pragma once
// The paper's confining pressure, the default of every tool that needs one: p R / k_n = 4e-5 for
// spheres, 6e-5 for disks (Zhuang et al. 1995, Sec. VII).
namespace granular {

constexpr double paper_pressure(int dim) { return dim == 2 ? 6e-5 : 4e-5; }

}  // namespace granular
