# fmea::policy — LibTorch MAPPO with the FMEA safety context. The only layer (with experiments)
# that links LibTorch.

# LibTorch's GEMM must bind to the system BLAS (libblas.so.3, OpenBLAS through Debian's
# alternatives). Ceres, linked statically, makes every executable need ATLAS's libf77blas.so.3
# directly; the dynamic loader searches an executable's own NEEDED list before LibTorch's, so
# ATLAS's sgemm_ would win and the linear layers would run about 1.6x slower (measured with
# bench/compare_pytorch.py). Listing libblas.so.3 right after LibTorch puts it first; LibTorch's
# CMake turns --as-needed on, and nothing of ours calls BLAS directly, hence --no-as-needed.
find_library(FMEA_RUNTIME_BLAS NAMES libblas.so.3 blas REQUIRED)
set(FMEA_BLAS_FIRST "-Wl,--no-as-needed,${FMEA_RUNTIME_BLAS}" "-Wl,--as-needed")
find_package(ZLIB REQUIRED)  # crc32 of the checkpoint files
fmea_library(policy
  SOURCES
    src/config.cpp
    src/data_parallel.cpp
    src/distributed.cpp
    src/flat_adam.cpp
    src/networks.cpp
    src/ppo.cpp
    src/semantics_state.cpp
    src/trainer.cpp
    src/rollout.cpp
    src/ppo_update.cpp
    src/macpo_step.cpp
    src/run_log.cpp
    src/checkpoint.cpp
    src/checkpoint_state.cpp
    src/evaluate.cpp
    src/export.cpp
    src/trust_region.cpp
  EXPORT fmeanetPolicyTargets
  PUBLIC_DEPS fmea::semantics fmea::env ${TORCH_LIBRARIES} ${FMEA_BLAS_FIRST}
  PRIVATE_DEPS fmea::solvers ZLIB::ZLIB)
install(EXPORT fmeanetPolicyTargets NAMESPACE fmea:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/fmeanet)
# torch/torch.h costs 15-23 s per translation unit: compile it once.
target_precompile_headers(fmea_policy PRIVATE <torch/torch.h>)
