// GoogleTest main for MPI tests: every rank runs every test, only rank 0 prints, and the exit
// status is the same on all ranks (failure anywhere fails everywhere).
#include <gtest/gtest.h>
#include <mpi.h>

#include "crnfrac/resistance.hpp"

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  ::testing::InitGoogleTest(&argc, argv);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  if (rank != 0) {
    auto& listeners = ::testing::UnitTest::GetInstance()->listeners();
    delete listeners.Release(listeners.default_result_printer());
  }
  int local = RUN_ALL_TESTS();
  int global = 0;
  MPI_Allreduce(&local, &global, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  crnfrac::petsc_finalize();  // a no-op unless a test started PETSc; must precede MPI_Finalize
  MPI_Finalize();
  return global;
}
