td_add_test(NAME test_engine_train SOURCES test_heatmap_target.cpp test_losses.cpp
            LIBS td_engine_train LABELS engine)
td_add_test(NAME test_engine_train_overfit SOURCES test_overfit.cpp
            LIBS td_engine_train LABELS engine slow TIMEOUT 900)
