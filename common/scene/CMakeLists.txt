# The Foxglove 3D scene (SceneUpdate, FrameTransforms as JSON) built from samples alone: the
# bridge's live /scene and /tf, and the recorder's (tests/unit/scene_test.cpp).
add_library(tandem_scene STATIC src/scene.cpp)
target_include_directories(tandem_scene PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tandem_scene PUBLIC tandem_control tandem_msgs nlohmann_json::nlohmann_json)
