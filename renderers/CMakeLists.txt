# renderers: GL contexts (OSMesa off screen, GLFW window) with one run-time GL loader, and the 3D
# sensor renderer that draws the synthetic world's camera images.
find_package(PkgConfig REQUIRED)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
find_package(glfw3 3.3 REQUIRED)

add_library(td_renderers STATIC
  gl/gl_api.cpp
  gl/gl_context.cpp
  gl/osmesa_context.cpp
  gl/glfw_context.cpp
  gl/shader.cpp
  color/colormap.cpp
  color/png_io.cpp
  sensor/ground_mesh.cpp
  sensor/sensor_renderer.cpp
)
td_target_defaults(td_renderers)
target_include_directories(td_renderers PUBLIC ${PROJECT_SOURCE_DIR})
# No libGL: every GL call goes through pointers from OSMesaGetProcAddress or glfwGetProcAddress.
target_link_libraries(td_renderers PUBLIC td::engine_core PRIVATE PkgConfig::OSMESA glfw
                      opencv_core opencv_imgproc opencv_imgcodecs)
add_library(td::renderers ALIAS td_renderers)

# Views (ImDrawList drawing from immutable view models), ImGui's OpenGL3 backend on our GL loader,
# the off-screen ImGui renderer, and figures (layout, recipes, PNG/MP4 export). Figures run the
# planner, so this part links the engine.
set(TD_IMGUI_BACKEND_SRC /usr/share/doc/libimgui-dev/examples/backends)
if(NOT EXISTS ${TD_IMGUI_BACKEND_SRC}/imgui_impl_opengl3.cpp)
  message(FATAL_ERROR "imgui_impl_opengl3.cpp not found in ${TD_IMGUI_BACKEND_SRC} (install libimgui-dev)")
endif()
target_sources(td_renderers PRIVATE
  imgui/imgui_impl_gl3_custom.cpp
  imgui/offscreen_imgui.cpp
  views/view_common.cpp
  views/bev_view.cpp
  views/camera_view.cpp
  views/heatmap_view.cpp
  views/attention_view.cpp
  views/filmstrip_view.cpp
  figure/scene_visual.cpp
  figure/figure.cpp
)
target_include_directories(td_renderers PUBLIC /usr/include/imgui)
set_source_files_properties(imgui/imgui_impl_gl3_custom.cpp PROPERTIES
  INCLUDE_DIRECTORIES "/usr/include/imgui/backends;${TD_IMGUI_BACKEND_SRC}")
# td_engine_eval (torch-free): the BEV colours samples by their PDM score against eval annotations.
target_link_libraries(td_renderers PUBLIC td_engine_runtime td_engine_data td_engine_eval imgui stb
                      opencv_videoio)
