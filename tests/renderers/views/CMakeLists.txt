# Renderer view tests: goldens, geometry and figure pieces, all off screen (OSMesa).
td_add_test(NAME test_renderers_views SOURCES test_views.cpp
            LIBS td::renderers ${OpenCV_LIBS} LABELS renderers TIMEOUT 120)
