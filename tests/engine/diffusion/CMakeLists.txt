td_add_test(NAME test_engine_diffusion SOURCES test_scheduler.cpp test_sampler.cpp
            LIBS td_engine_diffusion LABELS engine)
