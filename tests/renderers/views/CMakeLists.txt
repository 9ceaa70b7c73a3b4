# Renderer view tests: goldens, geometry and figure pieces, all off screen (OSMesa). The fixture's
# model run and the PDM-scored samples come from the studio core (td::studio); the renderers
# themselves link neither the planner nor the scorer.
td_add_test(NAME test_renderers_views SOURCES test_views.cpp
            LIBS td::renderers td::studio ${OpenCV_LIBS} LABELS renderers TIMEOUT 120)
