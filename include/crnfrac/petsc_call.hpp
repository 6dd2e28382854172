#pragma once
// PETSc error codes as exceptions (Debian's PETSc is built for C, so PetscCallThrow is unavailable).
#include <fmt/format.h>
#include <petscsys.h>

#include <stdexcept>

namespace crnfrac {

inline void petsc_check(PetscErrorCode code, const char* call) {
  if (code != 0) throw std::runtime_error(fmt::format("PETSc error {} in {}", static_cast<int>(code), call));
}

}  // namespace crnfrac

#define CRNFRAC_PETSC(call) ::crnfrac::petsc_check((call), #call)
