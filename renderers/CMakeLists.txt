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
