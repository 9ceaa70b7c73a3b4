# renderers: two libraries that draw view models and the engine's plain data types, nothing more.
#  td_render_views: no GL. Colour maps, PNG IO, the views (ImDrawList drawing from immutable view
#    models), figures (layout, the shared view-model builders, drawFigure, recipes) and the MP4
#    writer. Depends on view models and the engine's plain data types (header-only) alone.
#  td_renderers: the GL side. GL contexts (OSMesa off screen, GLFW window) with one run-time GL
#    loader, ImGui's OpenGL3 backend on it, the off-screen ImGui renderer and renderFigure, and the
#    3D sensor renderer that draws the synthetic world's camera images.
find_package(PkgConfig REQUIRED)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
find_package(glfw3 3.3 REQUIRED)

add_library(td_render_views STATIC
  color/colormap.cpp
  color/png_io.cpp
  views/view_common.cpp
  views/bev_view.cpp
  views/camera_view.cpp
  views/heatmap_view.cpp
  views/attention_view.cpp
  views/filmstrip_view.cpp
  figure/figure.cpp
)
td_target_defaults(td_render_views)
target_include_directories(td_render_views PUBLIC ${PROJECT_SOURCE_DIR} /usr/include/imgui)
target_link_libraries(td_render_views PUBLIC td::engine_core imgui stb
                      PRIVATE opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio)
add_library(td::render_views ALIAS td_render_views)

set(TD_IMGUI_BACKEND_SRC /usr/share/doc/libimgui-dev/examples/backends)
if(NOT EXISTS ${TD_IMGUI_BACKEND_SRC}/imgui_impl_opengl3.cpp)
  message(FATAL_ERROR "imgui_impl_opengl3.cpp not found in ${TD_IMGUI_BACKEND_SRC} (install libimgui-dev)")
endif()
add_library(td_renderers STATIC
  gl/gl_api.cpp
  gl/gl_context.cpp
  gl/osmesa_context.cpp
  gl/glfw_context.cpp
  gl/shader.cpp
  sensor/ground_mesh.cpp
  sensor/sensor_renderer.cpp
  imgui/imgui_impl_gl3_custom.cpp
  imgui/draw_passes.cpp
  imgui/offscreen_imgui.cpp
  figure/figure_render.cpp
)
td_target_defaults(td_renderers)
target_include_directories(td_renderers PUBLIC ${PROJECT_SOURCE_DIR})
set_source_files_properties(imgui/imgui_impl_gl3_custom.cpp PROPERTIES
  INCLUDE_DIRECTORIES "/usr/include/imgui/backends;${TD_IMGUI_BACKEND_SRC}")
# No libGL: every GL call goes through pointers from OSMesaGetProcAddress or glfwGetProcAddress.
target_link_libraries(td_renderers PUBLIC td_render_views td::engine_core PRIVATE PkgConfig::OSMESA glfw
                      opencv_core opencv_imgproc opencv_imgcodecs)
add_library(td::renderers ALIAS td_renderers)
