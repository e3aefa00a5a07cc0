// Compiles the precompiled header shared by the tests (tests/CMakeLists.txt); it runs nothing.
int main() { return 0; }
