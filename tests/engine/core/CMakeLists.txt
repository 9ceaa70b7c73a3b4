td_add_test(NAME test_engine_core SOURCES test_se2.cpp test_rng.cpp test_atomic_file.cpp test_allocator.cpp
            test_cpu_topology.cpp test_dir_lock.cpp test_hash.cpp
            LIBS td::engine_core LABELS engine)
