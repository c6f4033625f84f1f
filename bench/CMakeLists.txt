# Benchmarks: each prints its figure and the ratio to its stated limit or peer.

add_executable(daq_bench daq_bench.cpp)
target_link_libraries(daq_bench PRIVATE fogrig::daq fogrig::daq_testing)

add_executable(storage_bench storage_bench.cpp)
target_link_libraries(storage_bench PRIVATE fogrig::storage fogrig::storage_testing)

add_executable(allan_bench allan_bench.cpp)
target_link_libraries(allan_bench PRIVATE fogrig::pipelines fogrig::daq)

add_executable(certificate_bench certificate_bench.cpp)
target_link_libraries(certificate_bench PRIVATE fogrig::certificate fogrig::certificate_testing)

add_executable(lab_push_bench lab_push_bench.cpp)
target_link_libraries(lab_push_bench PRIVATE fogrig::lab fogrig::lab_testing fogrig::storage_testing)

add_executable(lab_serve_bench_lab lab_serve_bench_lab.cpp)
target_link_libraries(lab_serve_bench_lab PRIVATE fogrig::lab fogrig::lab_testing fogrig::storage_testing)
