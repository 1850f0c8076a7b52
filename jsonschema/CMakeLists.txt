add_library(granudamp_jsonschema STATIC validator.cpp pointer.cpp describe.cpp)
target_include_directories(granudamp_jsonschema PUBLIC ${GRANUDAMP_SOURCE_DIR})
target_link_libraries(granudamp_jsonschema PUBLIC nlohmann_json::nlohmann_json)
