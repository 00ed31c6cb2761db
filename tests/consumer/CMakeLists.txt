# A project of its own: the consumer of an installed trex (find_package).
cmake_minimum_required(VERSION 3.20)
project(trex_consumer LANGUAGES C)
find_package(trex 0.1 REQUIRED)
add_executable(consumer consumer.c)
target_link_libraries(consumer PRIVATE trex::trex_pipeline)
