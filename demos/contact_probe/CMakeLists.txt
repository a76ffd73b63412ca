add_executable(contact_probe main.cpp)
