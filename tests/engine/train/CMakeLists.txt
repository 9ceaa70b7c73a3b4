td_add_test(NAME test_engine_train SOURCES test_heatmap_target.cpp test_losses.cpp test_distributed.cpp
            LIBS td_engine_train LABELS engine)
td_add_test(NAME test_engine_train_overfit SOURCES test_overfit.cpp
            LIBS td_engine_train LABELS engine slow TIMEOUT 900)
td_add_test(NAME test_engine_train_augment SOURCES test_augment.cpp LIBS td_engine_train LABELS engine)
td_add_test(NAME test_engine_trainer SOURCES test_trainer.cpp
            LIBS td_engine_train td_engine_runtime td_engine_world LABELS engine TIMEOUT 300)
# `--init`: the Python script writes torchvision-named ResNet state_dicts (needs Python torch).
td_add_test(NAME test_engine_train_init SOURCES test_pretrained_init.cpp LIBS td_engine_train td_engine_runtime
            LABELS engine TIMEOUT 120)
target_compile_definitions(test_engine_train_init PRIVATE TD_TORCH_PYTHON="${TD_TORCH_PYTHON}")
