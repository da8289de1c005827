# One rank of a multi-process run; distributed_test.cpp starts two of them from the folder of
# policy_tests.
add_executable(distributed_worker distributed_worker.cpp)
target_link_libraries(distributed_worker PRIVATE fmea::policy)
target_precompile_headers(distributed_worker PRIVATE <torch/torch.h>)
fmea_warnings(distributed_worker)

fmea_test(policy_tests WHOLE
  SOURCES config_test.cpp ppo_test.cpp networks_test.cpp flat_adam_test.cpp trust_region_test.cpp
          trainer_test.cpp trainer_golden_test.cpp checkpoint_test.cpp
          distributed_test.cpp
          evaluate_reference_test.cpp export_test.cpp
  LIBS fmea::policy GTest::gmock)
# Also makes policy_tests depend on distributed_worker.
target_precompile_headers(policy_tests REUSE_FROM distributed_worker)
